// The crowd simulator on real Monaco data (OSM buildings + SRTM), its detector error model, and
// the placement → world tracking → world MOT scores run on it.
#include "fusion/crowd_sim/crowd_sim.hpp"
#include "fusion/crowd_sim/pipeline.hpp"
#include "ave/world/build/world_builder.hpp"

#include "ave/base/core/error.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

namespace ave::fusion::crowd_sim {
namespace {

constexpr char kOsm[] = "data/geo/monaco-latest.osm.pbf";
constexpr char kDem[] = "data/geo/N43E007.hgt";

ScenarioOptions test_scenario_options(std::uint64_t seed) {
  ScenarioOptions o;
  o.seed = seed;
  o.duration_s = 60.0;
  o.people = 14;
  o.cars = 4;
  o.fixed_cameras = 3;
  o.phones = 1;
  o.area_radius_m = 110.0;
  return o;
}

struct SimRun {
  Scenario scenario;
  Simulation simulation;
  PipelineResult result;
};

SimRun run_all(const world::raycast::WorldRaycaster& rc, std::uint64_t scenario_seed, std::uint64_t detector_seed) {
  SimRun r;
  r.scenario = make_scenario(rc, test_scenario_options(scenario_seed));
  r.simulation = simulate(r.scenario, rc, DetectorErrorModel{}, detector_seed);
  const PipelineOptions options;
  r.result = run_pipeline(r.scenario, r.simulation, rc, DetectorErrorModel{}, options);
  return r;
}

class CrowdSimMonaco : public ::testing::Test {
protected:
  // The world and one run are built once for the whole binary (building Monaco takes a while).
  static void SetUpTestSuite() {
    const auto osm = test::shared_file(kOsm);
    const auto dem = test::shared_file(kDem);
    if (!osm || !dem) return;
    const auto t0 = std::chrono::steady_clock::now();
    world::build::SquareAreaOptions a;
    a.osm_file = *osm;
    a.dem_file = *dem;
    a.centre_lat_deg = kMonacoCentreLatDeg;
    a.centre_lon_deg = kMonacoCentreLonDeg;
    world_ = std::make_unique<world::model::WorldModel>(world::build::build_square_area(a));
    rc_ = std::make_unique<world::raycast::WorldRaycaster>(*world_);
    const auto t1 = std::chrono::steady_clock::now();
    run_ = std::make_unique<SimRun>(run_all(*rc_, 7, 11));
    const auto t2 = std::chrono::steady_clock::now();
    std::printf("Monaco area: %zu buildings, %zu triangles, built in %.1f s; scenario + simulation + pipeline %.1f s\n",
                world_->buildings.size(), rc_->stats().triangles, std::chrono::duration<double>(t1 - t0).count(),
                std::chrono::duration<double>(t2 - t1).count());
    std::printf("%s", format_report(run_->scenario, run_->simulation, run_->result).c_str());
  }
  static void TearDownTestSuite() {
    run_.reset();
    rc_.reset();
    world_.reset();
  }
  void SetUp() override {
    AVE_REQUIRE_SHARED_FILE(osm, kOsm);
    AVE_REQUIRE_SHARED_FILE(dem, kDem);
    ASSERT_NE(run_, nullptr);
  }
  static inline std::unique_ptr<world::model::WorldModel> world_;
  static inline std::unique_ptr<world::raycast::WorldRaycaster> rc_;
  static inline std::unique_ptr<SimRun> run_;
};

TEST_F(CrowdSimMonaco, ObjectsMoveOnOpenGroundAtTheirSpeeds) {
  const Scenario& sc = run_->scenario;
  ASSERT_EQ(sc.objects.size(), 18U);
  EXPECT_GT(sc.walkable_points, 200U);
  EXPECT_GT(sc.covered_points, 30U);
  for (const SimObject& o : sc.objects) {
    ASSERT_GE(o.path.size(), 2U);
    if (o.cls == ObjectClass::person) {
      EXPECT_GE(o.speed_mps, 1.0);
      EXPECT_LE(o.speed_mps, 1.6);
      EXPECT_GE(o.height_m, 1.6);
      EXPECT_LE(o.height_m, 1.9);
    } else {
      EXPECT_GE(o.speed_mps, 8.0);
      EXPECT_LE(o.speed_mps, 14.0);
      EXPECT_DOUBLE_EQ(o.length_m, 4.5);
    }
    // Long enough for the whole run, and every point of it on terrain (not a roof, not inside).
    EXPECT_GE(o.path.back().s_m, o.speed_mps * sc.options.duration_s);
    for (std::size_t i = 0; i < o.path.size(); i += 7) {
      const auto z = ground_height_m(*rc_, o.path[i].p_W_m.x(), o.path[i].p_W_m.y());
      ASSERT_TRUE(z) << "object " << o.id << " point " << i;
      EXPECT_NEAR(*z, o.path[i].p_W_m.z(), 1e-6);
      EXPECT_LE(o.path[i].p_W_m.head<2>().norm(), sc.options.area_radius_m + 1e-6);
    }
    // Moving at its speed: 10 s apart, the path distance covered is speed * 10 s (straight-line
    // distance can only be shorter).
    const ObjectState a = o.state_at(20.0), b = o.state_at(30.0);
    EXPECT_LE((b.foot_W_m - a.foot_W_m).head<2>().norm(), o.speed_mps * 10.0 + 1e-6);
  }
  int fixed = 0, phones = 0;
  for (const SimCamera& c : sc.cameras) {
    if (c.kind == CameraKind::fixed) {
      ++fixed;
      const auto z = ground_height_m(*rc_, c.fixed_pose_W_C.p_W_m.x(), c.fixed_pose_W_C.p_W_m.y());
      ASSERT_TRUE(z);
      EXPECT_GE(c.fixed_pose_W_C.p_W_m.z() - *z, 4.0 - 1e-6);
      EXPECT_LE(c.fixed_pose_W_C.p_W_m.z() - *z, 8.0 + 1e-6);
      const double elevation = world::camera::optical_axis_direction(c.fixed_pose_W_C).elevation_deg;
      EXPECT_LE(elevation, -15.0 + 1e-6);
      EXPECT_GE(elevation, -30.0 - 1e-6);
    } else {
      ++phones;
    }
  }
  EXPECT_EQ(fixed, 3);
  EXPECT_EQ(phones, 1);
}

// The stated rates, checked on the counts: binomial and Poisson at 4 sigma.
TEST_F(CrowdSimMonaco, ErrorModelCountsMatchTheStatedRates) {
  const DetectorErrorModel model;
  long detectable = 0, small = 0, detected = 0, detected_small = 0, fa_drawn = 0, fa_emitted = 0;
  for (const SimFrame& f : run_->simulation.frames) {
    detectable += f.detectable;
    small += f.detectable_small;
    detected += f.detected;
    detected_small += f.detected_small;
    fa_drawn += f.false_alarms_drawn;
    fa_emitted += f.false_alarms_emitted;
    for (const SimDetection& d : f.detections) EXPECT_TRUE(d.detection.label == "person" || d.detection.label == "car");
  }
  const double n_large = static_cast<double>(detectable - small);
  ASSERT_GT(n_large, 500.0);
  const double p_large = static_cast<double>(detected - detected_small) / n_large;
  const double sd_large = std::sqrt(model.detection_probability * (1 - model.detection_probability) / n_large);
  std::printf("detection rate: %.4f of %.0f (stated %.2f), small boxes %.4f of %ld (stated %.2f)\n", p_large, n_large,
              model.detection_probability, small > 0 ? static_cast<double>(detected_small) / static_cast<double>(small) : 0.0,
              small, model.small_box_detection_probability);
  EXPECT_NEAR(p_large, model.detection_probability, 4 * sd_large);
  if (small >= 50) {
    const double ps = static_cast<double>(detected_small) / static_cast<double>(small);
    const double sd = std::sqrt(0.6 * 0.4 / static_cast<double>(small));
    EXPECT_NEAR(ps, model.small_box_detection_probability, 4 * sd);
  }
  const double frames = static_cast<double>(run_->simulation.frames.size());
  const double mean = model.false_alarms_per_frame * frames;
  std::printf("false alarms: %ld drawn over %.0f frames (expected %.1f), %ld emitted\n", fa_drawn, frames, mean, fa_emitted);
  EXPECT_NEAR(static_cast<double>(fa_drawn), mean, 4 * std::sqrt(mean));
  EXPECT_GE(static_cast<double>(fa_emitted), 0.9 * static_cast<double>(fa_drawn));
  EXPECT_LE(fa_emitted, fa_drawn);

  // Box noise: corner offsets over the true box height, for boxes well inside the image (so
  // clipping does not shrink the noise): standard deviation 3 %.
  double sum2 = 0;
  long n = 0;
  for (const SimFrame& f : run_->simulation.frames) {
    const auto& K = run_->scenario.cameras[static_cast<std::size_t>(f.camera)].intrinsics;
    for (const SimDetection& d : f.detections) {
      if (d.truth_object < 0) continue;
      const perception::detect::BoxPx& t = d.truth_box;
      if (t.x_px < 20 || t.y_px < 20 || t.right_px() > K.width_px - 20 || t.bottom_px() > K.height_px - 20) continue;
      for (const double e : {d.detection.box.x_px - t.x_px, d.detection.box.y_px - t.y_px,
                             d.detection.box.right_px() - t.right_px(), d.detection.box.bottom_px() - t.bottom_px()}) {
        sum2 += (e / t.h_px) * (e / t.h_px);
        ++n;
      }
    }
  }
  ASSERT_GT(n, 1000);
  const double sigma = std::sqrt(sum2 / static_cast<double>(n));
  std::printf("box noise: %.4f of the box height over %ld corner coordinates (stated %.3f)\n", sigma, n,
              model.box_sigma_fraction_of_height);
  EXPECT_NEAR(sigma, model.box_sigma_fraction_of_height, 0.1 * model.box_sigma_fraction_of_height);
}

TEST_F(CrowdSimMonaco, PoseErrorsFollowTheStatedModel) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  for (const SimCamera& cam : run_->scenario.cameras) {
    const Eigen::Matrix<double, 6, 6> cov = cam.reported_covariance();
    const double rot = cam.kind == CameraKind::fixed ? 0.1 : 0.5, pos = cam.kind == CameraKind::fixed ? 0.05 : 0.3;
    EXPECT_NEAR(std::sqrt(cov(0, 0)), rot * kDeg, 1e-12);
    EXPECT_NEAR(std::sqrt(cov(5, 5)), pos, 1e-12);
    double max_pos = 0, max_rot = 0;
    std::optional<Eigen::Vector3d> first_offset;
    bool constant = true;
    for (const SimFrame& f : run_->simulation.frames) {
      if (f.camera != cam.id) continue;
      const Eigen::Vector3d dp = f.true_pose_W_C.p_W_m - f.estimated_pose_W_C.p_W_m;
      const double dr = f.true_pose_W_C.q_W_C.angularDistance(f.estimated_pose_W_C.q_W_C);
      max_pos = std::max(max_pos, dp.norm());
      max_rot = std::max(max_rot, dr);
      if (!first_offset) first_offset = dp;
      else if ((dp - *first_offset).norm() > 1e-9) constant = false;
      EXPECT_TRUE(f.pose_covariance == cov);
    }
    // Bounded by 6 sigma of the 3-D norm; fixed cameras keep one calibration error.
    EXPECT_LT(max_pos, 6 * pos);
    EXPECT_LT(max_rot, 6 * rot * kDeg);
    EXPECT_GT(max_pos, 0.0);
    EXPECT_EQ(constant, cam.kind == CameraKind::fixed) << cam.name;
  }
}

TEST_F(CrowdSimMonaco, PlacementErrorIsSmallForFixedCameras) {
  const auto& by = run_->result.placement_by_kind;
  ASSERT_TRUE(by.contains("fixed"));
  ASSERT_TRUE(by.contains("fixed/person"));
  const ErrorStats& fixed = by.at("fixed");
  EXPECT_GT(fixed.placed, 500U);
  // People's box bottom is their ground contact (achieved: 0.75 m median on this seed, most of
  // it 0.1° of camera tilt and 3 % box noise amplified by grazing rays on Monaco's slopes).
  EXPECT_LT(by.at("fixed/person").median_m, 1.2);
  // Cars' box bottom is their nearest edge, up to 2.25 m from their centre (achieved 1.41 m
  // over both classes).
  EXPECT_LT(fixed.median_m, 2.0);
  // What the tracker is given (vague placements left out) is better than all placements.
  EXPECT_LT(by.at("fixed/person").sighting_median_m, by.at("fixed/person").median_m);
  RecordProperty("fixed_median_m", std::to_string(fixed.median_m));
  RecordProperty("fixed_p95_m", std::to_string(fixed.p95_m));
  if (by.contains("phone")) RecordProperty("phone_median_m", std::to_string(by.at("phone").median_m));
}

// With exact poses and exact boxes the only error left is the geometry of the box: its bottom
// centre is the projection of the footprint's nearest edge, not of its centre (people: within
// half their 0.5 m width; cars: up to half their 4.5 m length).
TEST_F(CrowdSimMonaco, ExactPosesAndBoxesPlacePeopleAtTheirFeet) {
  ScenarioOptions o = test_scenario_options(7);
  o.fixed_rotation_sigma_deg = o.phone_rotation_sigma_deg = 0.0;
  o.fixed_position_sigma_m = o.phone_position_sigma_m = 0.0;
  const Scenario sc = make_scenario(*rc_, o);
  DetectorErrorModel model;
  model.box_sigma_fraction_of_height = 0.0;
  model.false_alarms_per_frame = 0.0;
  const Simulation sim = simulate(sc, *rc_, model, 3);
  const PipelineOptions options;
  const PipelineResult r = run_pipeline(sc, sim, *rc_, model, options);
  std::printf("exact poses and boxes:\n%s", format_report(sc, sim, r).c_str());
  const auto& by = r.placement_by_kind;
  ASSERT_TRUE(by.contains("fixed/person"));
  EXPECT_LT(by.at("fixed/person").p95_m, 0.5);
  if (by.contains("phone/person")) {
    EXPECT_LT(by.at("phone/person").p95_m, 0.5);
  }
  if (by.contains("fixed/car")) {
    EXPECT_LT(by.at("fixed/car").median_m, 4.5);
  }
  // With good placement the tracker keeps people well (achieved MOTA 0.72, IDF1 0.85).
  EXPECT_GT(r.scores.people.mota, 0.6);
  EXPECT_GT(r.scores.people.idf1, 0.7);
}

TEST_F(CrowdSimMonaco, WorldTrackingScores) {
  const Scores& s = run_->result.scores;
  // Achieved on this seed: people MOTA 0.43, IDF1 0.66; all MOTA 0.18, IDF1 0.51; cars are
  // poor at 1 m (their placed point is an edge, not their centre), so only people are held high.
  EXPECT_GT(s.all.gt_boxes, 1000);
  EXPECT_GT(s.people.mota, 0.3);
  EXPECT_GT(s.people.idf1, 0.5);
  EXPECT_GT(s.all.mota, 0.0);
  EXPECT_GT(s.all.idf1, 0.4);
  EXPECT_LE(s.all.id_switches, 40);
  EXPECT_LT(s.all.motp, 1.0);
  RecordProperty("mota", std::to_string(s.all.mota));
  RecordProperty("idf1", std::to_string(s.all.idf1));
  RecordProperty("motp_m", std::to_string(s.all.motp));
}

TEST_F(CrowdSimMonaco, SameSeedSameResultsOtherSeedOthers) {
  const SimRun again = run_all(*rc_, 7, 11);
  const SimRun& a = *run_;
  ASSERT_EQ(again.simulation.frames.size(), a.simulation.frames.size());
  std::size_t dets_a = 0, dets_b = 0;
  for (std::size_t i = 0; i < a.simulation.frames.size(); ++i) {
    const auto& fa = a.simulation.frames[i].detections;
    const auto& fb = again.simulation.frames[i].detections;
    ASSERT_EQ(fa.size(), fb.size()) << "frame " << i;
    for (std::size_t j = 0; j < fa.size(); ++j) {
      EXPECT_EQ(fa[j].detection.box.x_px, fb[j].detection.box.x_px);
      EXPECT_EQ(fa[j].detection.box.h_px, fb[j].detection.box.h_px);
    }
    dets_a += fa.size();
    dets_b += fb.size();
  }
  EXPECT_EQ(dets_a, dets_b);
  EXPECT_EQ(again.result.sightings, a.result.sightings);
  EXPECT_EQ(again.result.confirmed_tracks, a.result.confirmed_tracks);
  EXPECT_EQ(again.result.scores.all.mota, a.result.scores.all.mota);
  EXPECT_EQ(again.result.scores.all.idf1, a.result.scores.all.idf1);
  EXPECT_EQ(again.result.scores.all.motp, a.result.scores.all.motp);

  // Another detector seed on the same scenario: other detections.
  const Simulation other = simulate(a.scenario, *rc_, DetectorErrorModel{}, 12);
  std::size_t dets_c = 0;
  for (const SimFrame& f : other.frames) dets_c += f.detections.size();
  EXPECT_NE(dets_c, dets_a);
}

TEST(CrowdSim, BadOptionsAreRejected) {
  const world::raycast::WorldRaycaster plane = world::raycast::WorldRaycaster::ground_plane(0.0);
  ScenarioOptions o;
  o.people = -1;
  EXPECT_THROW((void)make_scenario(plane, o), std::invalid_argument);
  // A world without open ground (only a plane: no terrain triangles to stand on).
  EXPECT_THROW((void)make_scenario(plane, ScenarioOptions{}), base::core::InputError);
  EXPECT_FALSE(ground_height_m(plane, 0, 0));
}

} // namespace
} // namespace ave::fusion::crowd_sim
