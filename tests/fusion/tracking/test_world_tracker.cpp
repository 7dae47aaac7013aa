#include "fusion/tracking/world_tracker.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <map>
#include <random>
#include <set>

namespace {

using ave::fusion::tracking::Sighting;
using ave::fusion::tracking::TrackerOptions;
using ave::fusion::tracking::WorldTracker;

constexpr std::int64_t kFrameNs = 100'000'000;  // 10 Hz

std::vector<float> colour(float r, float g, float b) {
  std::vector<float> v{r, g, b, 0.1f};
  double n = 0;
  for (float x : v) n += double(x) * x;
  for (float& x : v) x = float(x / std::sqrt(n));
  return v;
}

Sighting sighting_at(const Eigen::Vector2d& p, std::int64_t handle, std::vector<float> appearance = {},
                     std::string label = "person") {
  Sighting s;
  s.label = std::move(label);
  s.p_W_m = {p.x(), p.y(), 0.0};
  s.cov_W_m2 = Eigen::Matrix3d::Identity() * 0.04;
  s.appearance = std::move(appearance);
  s.confidence = 0.9;
  s.handle = handle;
  return s;
}

// Ground truth per handle, to count identity switches like the CLEAR MOT rules do.
struct IdentityCount {
  std::map<int, std::int64_t> last_track_of_truth;
  int switches = 0;
  void observe(int truth, std::int64_t track_id) {
    if (track_id == 0) return;
    auto it = last_track_of_truth.find(truth);
    if (it != last_track_of_truth.end() && it->second != track_id) ++switches;
    last_track_of_truth[truth] = track_id;
  }
};

TEST(WorldTracker, FollowsTwoPeopleWhoseNoisyPathsCrossWithoutSwitchingIdentities) {
  WorldTracker tracker;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.2);
  IdentityCount ids;
  std::set<std::int64_t> track_ids;
  for (int k = 0; k < 150; ++k) {
    const double t = k * 0.1;
    // Person 0 walks east at 1.4 m/s, person 1 walks north at 1.2 m/s; they cross at t = 7.5 s.
    const Eigen::Vector2d a(-10.5 + 1.4 * t + noise(rng), 0.0 + noise(rng));
    const Eigen::Vector2d b(0.0 + noise(rng), -9.0 + 1.2 * t + noise(rng));
    std::vector<Sighting> s{sighting_at(a, 0), sighting_at(b, 1)};
    if (k % 2) std::swap(s[0], s[1]);  // input order must not matter
    const auto results = tracker.update(k * kFrameNs, s);
    for (const auto& r : results) {
      ids.observe(int(r.handle), r.track_id);
      if (r.track_id) track_ids.insert(r.track_id);
    }
  }
  EXPECT_EQ(ids.switches, 0);
  EXPECT_EQ(track_ids, (std::set<std::int64_t>{1, 2}));
  const auto tracks = tracker.confirmed_tracks();
  ASSERT_EQ(tracks.size(), 2u);
  // The filters learned the walking velocities.
  for (const auto* track : tracks) {
    const Eigen::Vector3d v = track->filter.velocity_W_mps();
    EXPECT_TRUE(std::abs(v.norm() - 1.4) < 0.3 || std::abs(v.norm() - 1.2) < 0.3) << v.transpose();
  }
}

TEST(WorldTracker, ConfirmsOnlyAfterRepeatedSightingsAndForgetsOneOffFalseAlarms) {
  WorldTracker tracker;  // confirm_hits 3
  std::vector<std::int64_t> ids;
  for (int k = 0; k < 3; ++k) {
    const auto r = tracker.update(k * kFrameNs, std::vector<Sighting>{sighting_at({0.1 * k, 0}, k)});
    ids.push_back(r[0].track_id);
  }
  EXPECT_EQ(ids, (std::vector<std::int64_t>{0, 0, 1}));
  // A false alarm far away, once: it never becomes a track.
  tracker.update(3 * kFrameNs, std::vector<Sighting>{sighting_at({0.3, 0}, 3), sighting_at({40, 40}, 99)});
  for (int k = 4; k < 20; ++k) tracker.update(k * kFrameNs, std::vector<Sighting>{sighting_at({0.1 * k, 0}, k)});
  EXPECT_EQ(tracker.confirmed_tracks().size(), 1u);
  EXPECT_EQ(tracker.confirmed_tracks()[0]->points.size(), 20u);  // every sighting but the false alarm
}

TEST(WorldTracker, AppearanceKeepsIdentitiesWhenTwoPeopleMeetAndPartWithinTheGate) {
  // Two people walk towards each other, meet, and at once walk back where they came from:
  // motion alone predicts that they pass each other; only appearance says they turned round.
  auto run = [](bool with_appearance) {
    WorldTracker tracker;
    IdentityCount ids;
    const auto red = colour(1, 0, 0), blue = colour(0, 0, 1);
    for (int k = 0; k < 120; ++k) {
      const double t = k * 0.1;
      const double x = t < 4 ? -4.0 + 1.0 * t : -1.0 * (t - 4);
      const Eigen::Vector2d a(x - 0.05, 0), b(-x + 0.05, 0);
      std::vector<Sighting> s{sighting_at(a, 0, with_appearance ? red : std::vector<float>{}),
                              sighting_at(b, 1, with_appearance ? blue : std::vector<float>{})};
      for (const auto& r : tracker.update(k * kFrameNs, s)) ids.observe(int(r.handle), r.track_id);
    }
    return ids.switches;
  };
  EXPECT_EQ(run(true), 0);
  EXPECT_GT(run(false), 0) << "the scenario must be one that motion alone gets wrong";
}

TEST(WorldTracker, RecognisesAPersonSeenAgainMinutesLaterFromAnotherCamera) {
  TrackerOptions options;
  options.confirm_hits = 1;  // sparse photos: each sighting counts
  WorldTracker tracker(options);
  const auto red = colour(1, 0.2f, 0), green = colour(0, 1, 0.1f);
  auto first = tracker.update(0, std::vector<Sighting>{sighting_at({0, 0}, 1, red), sighting_at({5, 5}, 2, green)});
  ASSERT_NE(first[0].track_id, 0);
  ASSERT_NE(first[1].track_id, 0);
  // Two minutes later, another device: both have walked 60 m (0.5 m/s); the tracks have ended.
  auto s1 = sighting_at({60, 0}, 3, red), s2 = sighting_at({5, 65}, 4, green);
  s1.source_id = s2.source_id = 2;
  auto later = tracker.update(120'000'000'000, std::vector<Sighting>{s2, s1});
  EXPECT_EQ(later[1].track_id, first[0].track_id);
  EXPECT_EQ(later[0].track_id, first[1].track_id);
  EXPECT_TRUE(later[0].reidentified && later[1].reidentified);
  // Too far to have walked there in the time: a new identity, not a revived one.
  auto far = tracker.update(121'000'000'000, std::vector<Sighting>{sighting_at({900, 900}, 5, red)});
  EXPECT_FALSE(far[0].reidentified);
  EXPECT_NE(far[0].track_id, first[0].track_id);
}

TEST(WorldTracker, ForgetsEndedTracksOnlyWhenAskedTo) {
  for (const double forget_s : {-1.0, 30.0}) {
    TrackerOptions options;
    options.confirm_hits = 1;
    options.forget_ended_after_s = forget_s;
    WorldTracker tracker(options);
    tracker.update(0, std::vector<Sighting>{sighting_at({0, 0}, 1)});
    tracker.update(20'000'000'000, std::vector<Sighting>{sighting_at({500, 0}, 2)});  // the first has ended
    EXPECT_EQ(tracker.confirmed_tracks().size(), 2u);
    tracker.update(60'000'000'000, std::vector<Sighting>{sighting_at({900, 0}, 3)});
    EXPECT_EQ(tracker.confirmed_tracks().size(), forget_s < 0 ? 3u : 1u) << forget_s;
    EXPECT_EQ(tracker.track(3) != nullptr, true);
  }
}

TEST(WorldTracker, VehiclesAndPeopleNeverShareATrackButCarAndTruckMay) {
  TrackerOptions options;
  options.confirm_hits = 1;
  WorldTracker tracker(options);
  const auto a = tracker.update(0, std::vector<Sighting>{sighting_at({0, 0}, 1, {}, "car")});
  const auto b = tracker.update(kFrameNs, std::vector<Sighting>{sighting_at({0.5, 0}, 2, {}, "person")});
  EXPECT_NE(a[0].track_id, b[0].track_id);
  const auto c = tracker.update(2 * kFrameNs, std::vector<Sighting>{sighting_at({1.0, 0}, 3, {}, "truck"),
                                                                     sighting_at({0.5, 0.1}, 4, {}, "person")});
  EXPECT_EQ(c[0].track_id, a[0].track_id);
  EXPECT_EQ(c[1].track_id, b[0].track_id);
  EXPECT_EQ(tracker.track(a[0].track_id)->label, "car");  // majority of car, truck: ties keep the first
}

TEST(WorldTracker, IsDeterministic) {
  auto run = [] {
    WorldTracker tracker;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-20, 20);
    std::vector<std::int64_t> out;
    for (int k = 0; k < 60; ++k) {
      std::vector<Sighting> s;
      for (int i = 0; i < 6; ++i) s.push_back(sighting_at({u(rng) * 0.05 + i * 4, u(rng) * 0.05 + 0.1 * k}, i));
      for (const auto& r : tracker.update(k * kFrameNs, s)) out.push_back(r.track_id);
    }
    return out;
  };
  EXPECT_EQ(run(), run());
}

TEST(TrackerOptions, RoundTripsThroughJsonAndRejectsUnknownKeys) {
  TrackerOptions o;
  o.confirm_hits = 5;
  o.gate_distance_m = 12.5;
  const auto back = TrackerOptions::from_json(o.to_json());
  EXPECT_EQ(back.confirm_hits, 5);
  EXPECT_DOUBLE_EQ(back.gate_distance_m, 12.5);
  EXPECT_THROW(TrackerOptions::from_json(nlohmann::json{{"confirm_hitz", 2}}), std::invalid_argument);
  EXPECT_THROW(TrackerOptions::from_json(nlohmann::json{{"confirm_hits", 0}}), std::invalid_argument);
}

} // namespace
