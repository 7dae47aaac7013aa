// Tracks from the store into the viewer's model: loading (worlds, sessions, clocks, order) and
// filtering by class and time.
#include "ave/base/core/error.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ave/app/scene/track_overlay.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

namespace {

using namespace ave;
using app::scene::TrackFilter;

world::model::WorldModel overlay_world() {
  world::model::WorldModel w;
  w.anchor.lat_deg = 43.7384;
  w.anchor.lon_deg = 7.4246;
  w.anchor.utm_zone = 32;
  w.anchor.northern_hemisphere = true;
  return w;
}

constexpr std::int64_t t0 = 1'700'000'000'000'000'000;
constexpr std::int64_t s = 1'000'000'000;

struct OverlayFixture {
  test::ScratchDir dir;
  ingest::store::Store store = ingest::store::Store::open(dir / "ave.db");
  world::model::WorldModel world = overlay_world();
  std::int64_t world_id = 0, other_world_id = 0;
  std::int64_t session_a = 0, session_b = 0;

  OverlayFixture() {
    world_id = ave::ingest::store::ensure_world_record(store, world.anchor, "town");
    ingest::store::Transaction tx(store);
    ingest::store::WorldRecord other;
    other.name = "elsewhere";
    other.anchor_lat_deg = 48.0;
    other.anchor_lon_deg = 11.0;
    other.utm_zone = 32;
    other_world_id = store.add_world(other);
    ingest::store::SessionRecord sr;
    sr.kind = ingest::store::SessionKind::live;
    sr.started_utc_ns = t0;
    session_a = store.add_session(sr);
    session_b = store.add_session(sr);
    tx.commit();
  }

  std::int64_t add_track(std::int64_t session, const std::string& label) {
    ingest::store::Transaction tx(store);
    ingest::store::TrackRecord t;
    t.session_id = session;
    t.label = label;
    const auto id = store.add_track(t);
    tx.commit();
    return id;
  }

  std::int64_t add_point(std::int64_t track, std::optional<std::int64_t> utc_ns, std::optional<std::int64_t> host_ns,
                         const Eigen::Vector3d& p, std::optional<std::int64_t> in_world = std::nullopt) {
    ingest::store::Transaction tx(store);
    ingest::store::TrackPointRecord tp;
    tp.track_id = track;
    tp.world_id = in_world.value_or(world_id);
    tp.utc_ns = utc_ns;
    tp.host_ns = host_ns;
    tp.p_W_m = {p.x(), p.y(), p.z()};
    tp.meta = {{"cov_W_m2", {1, 0, 0, 0, 1, 0, 0, 0, 4}}, {"placement", "terrain"}};
    const auto id = store.add_track_point(tp);
    tx.commit();
    return id;
  }
};

TEST(TrackClass, FirstWordLowerCasedAndGroups) {
  EXPECT_EQ(app::scene::track_class("person"), "person");
  EXPECT_EQ(app::scene::track_class("Car 3"), "car");
  EXPECT_EQ(app::scene::track_class("  truck\t7"), "truck");
  EXPECT_EQ(app::scene::track_class(""), "unlabelled");
  EXPECT_EQ(app::scene::class_group("person"), app::scene::ClassGroup::person);
  EXPECT_EQ(app::scene::class_group("car"), app::scene::ClassGroup::vehicle);
  EXPECT_EQ(app::scene::class_group("bus"), app::scene::ClassGroup::vehicle);
  EXPECT_EQ(app::scene::class_group("dog"), app::scene::ClassGroup::other);
}

TEST(TrackOverlay, LoadsTracksInThisWorldInTimeOrder) {
  OverlayFixture f;
  const auto walker = f.add_track(f.session_a, "person");
  // Inserted out of order: the overlay orders sightings by time.
  const auto p2 = f.add_point(walker, t0 + 2 * s, t0 + 9, {20, 5, 1.5});
  const auto p0 = f.add_point(walker, t0, std::nullopt, {0, 5, 1.0});
  const auto p1 = f.add_point(walker, t0 + 1 * s, std::nullopt, {10, 5, 1.2});
  f.add_point(walker, t0 + 3 * s, std::nullopt, {30, 5, 1.0}, f.other_world_id);  // another world: not here
  const auto car = f.add_track(f.session_b, "Car 2");
  const auto c0 = f.add_point(car, std::nullopt, 5 * s, {-40, -10, 0.5});  // host clock only
  f.add_track(f.session_b, "bicycle");                                      // no points yet

  app::scene::TrackLoadReport report;
  const app::scene::TrackOverlay all = app::scene::load_tracks(f.store, f.world, {}, &report);
  EXPECT_EQ(report.tracks, 3u);
  EXPECT_EQ(report.points, 4u);
  EXPECT_EQ(report.points_in_other_worlds, 1u);
  ASSERT_EQ(all.tracks().size(), 3u);
  EXPECT_EQ(all.sighting_count(), 4u);
  const app::scene::Track* w = all.find(walker);
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->object_class, "person");
  EXPECT_EQ(w->session_id, f.session_a);
  ASSERT_EQ(w->sightings.size(), 3u);
  EXPECT_EQ(w->sightings[0].point_id, p0);
  EXPECT_EQ(w->sightings[1].point_id, p1);
  EXPECT_EQ(w->sightings[2].point_id, p2);
  EXPECT_EQ(w->sightings[2].time_ns, t0 + 2 * s);  // UTC preferred over the host clock
  EXPECT_TRUE(w->sightings[2].utc);
  EXPECT_EQ(w->sightings[1].p_W_m, Eigen::Vector3d(10, 5, 1.2));
  EXPECT_EQ(w->first_ns(), t0);
  EXPECT_EQ(w->last_ns(), t0 + 2 * s);
  const app::scene::Track* c = all.find(car);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->label, "Car 2");
  EXPECT_EQ(c->object_class, "car");
  ASSERT_EQ(c->sightings.size(), 1u);
  EXPECT_EQ(c->sightings[0].point_id, c0);
  EXPECT_EQ(c->sightings[0].time_ns, 5 * s);
  EXPECT_FALSE(c->sightings[0].utc);
  EXPECT_EQ(all.classes(), (std::vector<std::string>{"bicycle", "car", "person"}));
  EXPECT_EQ(all.start_ns(), 5 * s);
  EXPECT_EQ(all.end_ns(), t0 + 2 * s);

  app::scene::TrackLoadOptions only_a;
  only_a.session_id = f.session_a;
  const app::scene::TrackOverlay a = app::scene::load_tracks(f.store, f.world, only_a);
  ASSERT_EQ(a.tracks().size(), 1u);
  EXPECT_EQ(a.tracks()[0].track_id, walker);
  only_a.session_id = 999;
  EXPECT_TRUE(app::scene::load_tracks(f.store, f.world, only_a).empty());

  // A world the store has no record of: no points are in it.
  world::model::WorldModel far = f.world;
  far.anchor.lat_deg = 40.0;
  app::scene::TrackLoadReport far_report;
  const app::scene::TrackOverlay none = app::scene::load_tracks(f.store, far, {}, &far_report);
  EXPECT_EQ(none.sighting_count(), 0u);
  EXPECT_EQ(far_report.points_in_other_worlds, 5u);
}

app::scene::TrackOverlay two_tracks() {
  app::scene::Track person;
  person.track_id = 1;
  person.label = "person";
  person.object_class = "person";
  for (int i = 0; i < 5; ++i)
    person.sightings.push_back({100 + i, i * 10 * s, true, Eigen::Vector3d(i * 2.0, 0, 0), std::nullopt, std::nullopt});
  app::scene::Track car;
  car.track_id = 2;
  car.label = "car";
  car.object_class = "car";
  for (int i = 0; i < 3; ++i)
    car.sightings.push_back({200 + i, (25 + i * 10) * s, true, Eigen::Vector3d(0, i * 5.0, 0), std::nullopt, std::nullopt});
  app::scene::Track empty;
  empty.track_id = 3;
  empty.label = "truck";
  empty.object_class = "truck";
  // Given out of order: the overlay sorts tracks by id.
  return app::scene::TrackOverlay({car, empty, person});
}

TEST(TrackOverlay, FilterByTimelineTime) {
  const app::scene::TrackOverlay o = two_tracks();
  ASSERT_EQ(o.tracks()[0].track_id, 1);
  // Live (no cursor): every sighting; the marker at the last one.
  auto shown = o.shown({});
  ASSERT_EQ(shown.size(), 2u);  // the track without sightings is never shown
  EXPECT_EQ(shown[0].track->track_id, 1);
  EXPECT_EQ(shown[0].sightings().size(), 5u);
  EXPECT_EQ(shown[0].current().p_W_m, Eigen::Vector3d(8, 0, 0));
  EXPECT_EQ(shown[1].current().p_W_m, Eigen::Vector3d(0, 10, 0));
  // At 25 s: the person's sightings at 0, 10, 20 s (marker at 20 s) and the car's first.
  TrackFilter at25;
  at25.at_time_ns = 25 * s;
  shown = o.shown(at25);
  ASSERT_EQ(shown.size(), 2u);
  EXPECT_EQ(shown[0].begin, 0u);
  EXPECT_EQ(shown[0].end, 3u);
  EXPECT_EQ(shown[0].current().time_ns, 20 * s);
  EXPECT_EQ(shown[0].current().p_W_m, Eigen::Vector3d(4, 0, 0));
  EXPECT_EQ(shown[1].sightings().size(), 1u);
  EXPECT_EQ(shown[1].current().time_ns, 25 * s);  // a sighting exactly at the cursor is shown
  // Before the car was first seen: only the person.
  TrackFilter at5;
  at5.at_time_ns = 5 * s;
  shown = o.shown(at5);
  ASSERT_EQ(shown.size(), 1u);
  EXPECT_EQ(shown[0].track->track_id, 1);
  EXPECT_EQ(shown[0].sightings().size(), 1u);
  TrackFilter before;
  before.at_time_ns = -1;
  EXPECT_TRUE(o.shown(before).empty());
}

TEST(TrackOverlay, FilterByWindowAndClass) {
  const app::scene::TrackOverlay o = two_tracks();
  TrackFilter window;
  window.from_ns = 15 * s;
  window.to_ns = 35 * s;
  auto shown = o.shown(window);
  ASSERT_EQ(shown.size(), 2u);
  EXPECT_EQ(shown[0].begin, 2u);  // person at 20, 30 s
  EXPECT_EQ(shown[0].end, 4u);
  EXPECT_EQ(shown[0].current().time_ns, 30 * s);
  EXPECT_EQ(shown[1].begin, 0u);  // car at 25, 35 s
  EXPECT_EQ(shown[1].end, 2u);
  // The window and the cursor together: (from, min(to, t)].
  window.at_time_ns = 22 * s;
  shown = o.shown(window);
  ASSERT_EQ(shown.size(), 1u);
  EXPECT_EQ(shown[0].track->track_id, 1);
  EXPECT_EQ(shown[0].current().time_ns, 20 * s);
  // Classes: only cars; a class none of the tracks has shows nothing.
  TrackFilter cars;
  cars.classes = std::set<std::string>{"car"};
  shown = o.shown(cars);
  ASSERT_EQ(shown.size(), 1u);
  EXPECT_EQ(shown[0].track->object_class, "car");
  cars.classes = std::set<std::string>{};
  EXPECT_TRUE(o.shown(cars).empty());
  EXPECT_TRUE(cars.shows_time(0));
  EXPECT_FALSE(cars.shows_class("car"));
}

TEST(StoreTrackSource, SeesPointsAnotherConnectionAdds) {
  OverlayFixture f;
  const auto walker = f.add_track(f.session_a, "person");
  f.add_point(walker, t0, std::nullopt, {0, 0, 0});
  app::scene::StoreTrackSource source(f.store.database_path(), f.world);
  EXPECT_NE(source.describe().find("ave.db"), std::string::npos);
  const app::scene::TrackOverlay first = source.load();
  EXPECT_EQ(first.sighting_count(), 1u);
  EXPECT_EQ(source.load(), first);  // nothing new: the same overlay
  f.add_point(walker, t0 + s, std::nullopt, {1, 0, 0});  // the tracker, through its own connection
  const app::scene::TrackOverlay second = source.load();
  EXPECT_EQ(second.sighting_count(), 2u);
  EXPECT_NE(second, first);
  EXPECT_THROW(app::scene::StoreTrackSource(f.dir / "missing.db", f.world), base::core::InputError);
}

} // namespace
