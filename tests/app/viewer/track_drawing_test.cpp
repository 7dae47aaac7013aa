// Tracks in the viewer, GL-free: primitives, colours, time labels and their declutter, the
// Tracks panel's filter, flying to a track, and the track options.
#include "ave/base/core/error.hpp"
#include "ave/app/viewer/camera_controller.hpp"
#include "ave/app/viewer/track_drawing.hpp"
#include "ave/app/viewer/viewer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace {

using namespace ave;
constexpr std::int64_t ns_per_s = 1'000'000'000;

app::scene::Track make_track(std::int64_t id, const std::string& label, std::vector<std::pair<std::int64_t, Eigen::Vector3d>> pts,
                        bool utc = true) {
  app::scene::Track t;
  t.track_id = id;
  t.label = label;
  t.object_class = app::scene::track_class(label);
  std::int64_t pid = id * 100;
  for (const auto& [time, p] : pts) t.sightings.push_back({pid++, time, utc, p, std::nullopt, std::nullopt});
  return t;
}

TEST(TrackDrawing, ClassColoursTellPeopleFromVehicles) {
  const auto person = app::viewer::class_colour("person");
  const auto car = app::viewer::class_colour("car");
  const auto dog = app::viewer::class_colour("dog");
  EXPECT_EQ(app::viewer::class_colour("truck"), car);  // one colour per group
  EXPECT_EQ(app::viewer::class_colour("pedestrian"), person);
  const auto dist = [](const std::array<float, 4>& a, const std::array<float, 4>& b) {
    return std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]);
  };
  EXPECT_GT(dist(person, car), 0.8f);
  EXPECT_GT(dist(person, dog), 0.8f);
  EXPECT_GT(dist(car, dog), 0.8f);
  // None is the sky's colour (the renderer's default clear colour).
  const std::array<float, 4> sky{0.62f, 0.74f, 0.86f, 1.0f};
  for (const auto& c : {person, car, dog}) EXPECT_GT(dist(c, sky), 0.5f);
}

TEST(TrackDrawing, MarkerAtTheCurrentSightingLineThroughTheShownOnes) {
  const app::scene::TrackOverlay o({make_track(1, "person", {{0, {0, 0, 10}}, {10 * ns_per_s, {5, 0, 10}}, {20 * ns_per_s, {9, 3, 11}}}),
                               make_track(2, "car 4", {{5 * ns_per_s, {-20, 0, 9}}})});
  app::scene::TrackFilter f;
  f.at_time_ns = 15 * ns_per_s;
  const auto shown = o.shown(f);
  app::viewer::TrackStyle style;
  style.lift_m = 0.5;
  const app::viewer::TrackPrimitives p = app::viewer::track_primitives(shown, style);
  ASSERT_EQ(p.markers.size(), 2u);
  ASSERT_EQ(p.lines.size(), 1u);  // the car has one sighting: a marker, no line
  EXPECT_EQ(p.markers[0].p_W_m, Eigen::Vector3d(5, 0, 10.5));  // the person at 10 s, lifted
  EXPECT_EQ(p.markers[0].rgba, app::viewer::class_colour("person"));
  EXPECT_EQ(p.markers[1].p_W_m, Eigen::Vector3d(-20, 0, 9.5));
  EXPECT_EQ(p.markers[1].rgba, app::viewer::class_colour("car"));
  ASSERT_EQ(p.lines[0].points_W_m.size(), 2u);
  EXPECT_EQ(p.lines[0].points_W_m[0], Eigen::Vector3d(0, 0, 10.5));
  // A dot at the person's earlier sighting (the later one has the pin), none for the car.
  ASSERT_EQ(p.dots.size(), 1u);
  EXPECT_EQ(p.dots[0].shape, app::render::OverlayMarker::Shape::dot);
  EXPECT_EQ(p.dots[0].p_W_m, Eigen::Vector3d(0, 0, 10.5));
  EXPECT_EQ(p.markers[0].shape, app::render::OverlayMarker::Shape::pin);
  EXPECT_EQ(p.markers_and_dots().size(), 3u);
  EXPECT_EQ(p.lines[0].width_px, style.line_width_px);
  // The selected track stands out; lines can be switched off.
  style.selected_track = 1;
  style.lines = false;
  const app::viewer::TrackPrimitives sel = app::viewer::track_primitives(shown, style);
  EXPECT_TRUE(sel.lines.empty());
  EXPECT_TRUE(sel.dots.empty());  // dots belong to the lines
  EXPECT_GT(sel.markers[0].size_px, sel.markers[1].size_px);
  style.lines = true;
  EXPECT_GT(app::viewer::track_primitives(shown, style).lines[0].width_px, style.line_width_px);
}

TEST(TrackDrawing, TimeTexts) {
  app::scene::TrackSighting utc;
  utc.utc = true;
  utc.time_ns = 1'700'000'000'000'000'000 + 450'000'000;  // 2023-11-14 22:13:20.45 UTC
  EXPECT_EQ(app::viewer::sighting_time_text(utc, 0), "22:13:20.4");
  app::scene::TrackSighting host;
  host.time_ns = 7'250'000'000;
  EXPECT_EQ(app::viewer::sighting_time_text(host, 2'000'000'000), "+5.2 s");
  host.time_ns = 1'000'000'000;
  EXPECT_EQ(app::viewer::sighting_time_text(host, 2'000'000'000), "-1.0 s");
}

TEST(TrackDrawing, TimeLabelsAtProjectedSightingsDecluttered) {
  // A camera 100 m above the origin looking straight down: image x east, y south, f = 100 px.
  app::render::ViewCamera cam;
  cam.intrinsics.width_px = 200;
  cam.intrinsics.height_px = 200;
  cam.intrinsics.fx_px = cam.intrinsics.fy_px = 100;
  cam.intrinsics.cx_px = cam.intrinsics.cy_px = 100;
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitX();
  r.col(1) = -Eigen::Vector3d::UnitY();
  r.col(2) = -Eigen::Vector3d::UnitZ();
  cam.pose.q_W_C = Eigen::Quaterniond(r);
  cam.pose.p_W_m = Eigen::Vector3d(0, 0, 100);
  // Sightings 1 m (1 px) apart along x, then one 60 m east (60 px), then one outside the image,
  // then one above the camera (behind it).
  std::vector<std::pair<std::int64_t, Eigen::Vector3d>> pts;
  for (int i = 0; i < 10; ++i) pts.push_back({i * ns_per_s, Eigen::Vector3d(i, 0, 0)});
  pts.push_back({20 * ns_per_s, Eigen::Vector3d(-60, 0, 0)});
  pts.push_back({30 * ns_per_s, Eigen::Vector3d(500, 0, 0)});
  const app::scene::TrackOverlay o({make_track(1, "person", pts, false)});
  const auto shown = o.shown({});
  auto labels = app::viewer::time_labels(shown, cam, 0, 0.0, 48.0);
  // The latest (outside the image) has none; the one 60 m west is the first label, "current"
  // only for the latest shown sighting, which is outside: so none is current.
  ASSERT_EQ(labels.size(), 2u);
  EXPECT_EQ(labels[0].text, "+20.0 s");
  EXPECT_NEAR(labels[0].pixel.x(), 40.0, 1e-9);
  EXPECT_NEAR(labels[0].pixel.y(), 100.0, 1e-9);
  EXPECT_FALSE(labels[0].current);
  EXPECT_EQ(labels[1].text, "+9.0 s");  // then the cluster near the centre: its latest only
  EXPECT_NEAR(labels[1].pixel.x(), 109.0, 1e-9);
  // At 9.5 s the cluster's latest (9 s) is current and labelled; spacing 0 labels every one.
  app::scene::TrackFilter at;
  at.at_time_ns = 9 * ns_per_s + ns_per_s / 2;
  labels = app::viewer::time_labels(o.shown(at), cam, 0, 0.0, 0.0);
  ASSERT_EQ(labels.size(), 10u);
  EXPECT_TRUE(labels[0].current);
  EXPECT_EQ(labels[0].point_id, 109);
  // Lifted sightings project where the lifted point is: 50 m up at 100 m is twice as far out.
  labels = app::viewer::time_labels(o.shown(at), cam, 0, 50.0, 1000.0);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_NEAR(labels[0].pixel.x(), 100.0 + 9.0 * 2.0, 1e-9);
  // Behind the camera: nothing.
  cam.pose.p_W_m.z() = -5;
  EXPECT_TRUE(app::viewer::time_labels(o.shown(at), cam, 0).empty());
}

TEST(TrackControls, ClassesFromTheTracksAndTheInitialChoice) {
  const app::scene::TrackOverlay o({make_track(1, "person", {{0, {0, 0, 0}}}), make_track(2, "car", {{0, {1, 0, 0}}})});
  app::viewer::TrackControls c;
  c.update_classes(o, std::set<std::string>{"car"});
  ASSERT_EQ(c.classes.size(), 2u);
  EXPECT_FALSE(c.classes.at("person"));
  EXPECT_TRUE(c.classes.at("car"));
  c.classes["person"] = true;  // the operator ticks it
  const app::scene::TrackOverlay more({make_track(1, "person", {{0, {0, 0, 0}}}), make_track(3, "bus", {{0, {0, 0, 0}}})});
  c.update_classes(more, std::set<std::string>{"car"});
  EXPECT_TRUE(c.classes.at("person"));  // a choice made stays
  EXPECT_FALSE(c.classes.at("bus"));    // a new class outside --classes starts hidden
  app::viewer::TrackControls all;
  all.update_classes(more, std::nullopt);
  EXPECT_TRUE(all.classes.at("bus"));
  // The filter: ticked classes, the window (either way round), the cursor.
  c.window = true;
  c.from_ns = 30;
  c.to_ns = 10;
  const app::scene::TrackFilter f = c.filter(25);
  ASSERT_TRUE(f.classes);
  EXPECT_EQ(*f.classes, (std::set<std::string>{"car", "person"}));
  EXPECT_EQ(f.from_ns, 10);
  EXPECT_EQ(f.to_ns, 30);
  EXPECT_EQ(f.at_time_ns, 25);
  c.window = false;
  EXPECT_FALSE(c.filter(std::nullopt).from_ns);
  EXPECT_EQ(o.shown(c.filter(std::nullopt)).size(), 2u);
}

TEST(CameraControllerFocus, PutsTheTrackAtTheImageCentreLookingDown) {
  app::viewer::CameraController c;
  c.set_orbit(Eigen::Vector3d::Zero(), 200.0, 0.3, -0.1);  // nearly level
  const Eigen::Vector3d target(40, -25, 3);
  c.focus(target, 60.0);
  EXPECT_NEAR((c.target_W() - target).norm(), 0.0, 1e-9);
  EXPECT_NEAR(c.distance_m(), 60.0, 1e-9);
  const app::render::ViewCamera v = c.view_camera(640, 480);
  const auto px = v.intrinsics.project(v.pose.to_camera(target));
  ASSERT_TRUE(px);
  EXPECT_NEAR(px->x(), 320.0, 1e-6);
  EXPECT_NEAR(px->y(), 240.0, 1e-6);
  const world::camera::AxisDirection d = world::camera::optical_axis_direction(c.pose());
  EXPECT_LE(d.elevation_deg, -20.0 + 1e-9);
  EXPECT_NEAR(d.azimuth_grid_deg, 0.3 * 180.0 / std::numbers::pi, 1e-6);  // the azimuth is kept
}

TEST(ViewerOptionsTracks, ClassesAreNormalisedAndChecked) {
  app::viewer::ViewerOptions o;
  o.world_file = "w.aveworld";
  o.track_classes = std::set<std::string>{"Car", "person"};
  EXPECT_EQ(*o.resolved().track_classes, (std::set<std::string>{"car", "person"}));
  EXPECT_NE(o.resolved().to_string().find("track_classes = car,person"), std::string::npos);
  o.track_classes = std::set<std::string>{" "};
  EXPECT_THROW(o.resolved(), base::core::InputError);
  o.track_classes.reset();
  o.tracks_refresh_s = 0;
  EXPECT_THROW(o.resolved(), base::core::InputError);
}

} // namespace
