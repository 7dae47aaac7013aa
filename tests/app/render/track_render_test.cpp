// Tracks drawn over the synthetic town (ave_world_synth, built like `ave world build`): a known
// person's and a known car's sightings in the streets, seen from straight above and from a
// street corner. Markers must appear at the projected pixels of their objects in their class's
// colour, lines only between the sightings, nothing for a class filtered out, and nothing
// behind a building.
#include "render_test_support.hpp"

#include "ave/app/scene/track_overlay.hpp"
#include "ave/app/viewer/track_drawing.hpp"
#include "ave/world/synth/synth_town.hpp"
#include "ave/world/build/world_builder.hpp"
#include "test_support.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>

namespace ave::app::render::test {
namespace {

constexpr int W = 320, H = 240;

struct Town {
  world::synth::SynthTownManifest manifest;
  world::model::WorldModel world;
  double ground_m(double x, double y) const {
    return world::synth::synth_terrain_height_m(manifest, world.anchor.easting_m + x, world.anchor.northing_m + y);
  }
  Eigen::Vector3d on_ground(double x, double y) const { return {x, y, ground_m(x, y)}; }
};

const Town& town() {
  static const Town t = [] {
    static ave::test::ScratchDir dir;  // lives as long as the town
    Town out;
    out.manifest = world::synth::write_synth_town(dir / "town");
    world::build::WorldBuildOptions o;
    o.osm_file = out.manifest.osm_file;
    o.dem_file = out.manifest.dem_file;
    o.anchor = world::synth::SynthTownOptions{}.anchor;  // W's origin at the town's centre
    out.world = world::build::build_world(o).world;
    return out;
  }();
  return t;
}

// A person walking east along the street y = 0 (the grid's blocks are at y = ±17 m, ±51 m, ...)
// and a car driving north along x = 0, both on the terrain.
app::scene::TrackOverlay street_tracks(const Town& t) {
  app::scene::Track person;
  person.track_id = 1;
  person.label = "person";
  person.object_class = "person";
  const std::array<Eigen::Vector2d, 3> walk{Eigen::Vector2d(-55, 0.5), Eigen::Vector2d(-8, 1.5), Eigen::Vector2d(40, -1)};
  for (std::size_t i = 0; i < walk.size(); ++i)
    person.sightings.push_back({static_cast<std::int64_t>(10 + i), static_cast<std::int64_t>(i) * 20'000'000'000, true,
                                t.on_ground(walk[i].x(), walk[i].y()), std::nullopt, std::nullopt});
  app::scene::Track car;
  car.track_id = 2;
  car.label = "car 7";
  car.object_class = "car";
  car.sightings.push_back({20, 5'000'000'000, true, t.on_ground(1, -62), std::nullopt, std::nullopt});
  car.sightings.push_back({21, 25'000'000'000, true, t.on_ground(-1, -28), std::nullopt, std::nullopt});
  return app::scene::TrackOverlay({person, car});
}

// Straight down from 150 m above the town's centre: image x east, image y south.
ViewCamera top_down(const Town& t) {
  ViewCamera c;
  c.intrinsics = world::camera::CameraIntrinsics::from_hfov(W, H, 60.0);
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitX();
  r.col(1) = -Eigen::Vector3d::UnitY();
  r.col(2) = -Eigen::Vector3d::UnitZ();
  c.pose.q_W_C = Eigen::Quaterniond(r);
  c.pose.p_W_m = Eigen::Vector3d(0, 0, t.ground_m(0, 0) + 150.0);
  c.near_m = 1.0;
  c.far_m = 2000.0;
  return c;
}

Eigen::Vector2d pixel_of(const ViewCamera& c, const Eigen::Vector3d& p_W) {
  const auto px = c.intrinsics.project(c.pose.to_camera(p_W));
  EXPECT_TRUE(px.has_value());
  return px.value_or(Eigen::Vector2d(-1, -1));
}

bool is_colour(const std::uint8_t* p, const std::array<float, 4>& rgba, int tolerance = 8) {
  for (int k = 0; k < 3; ++k)
    if (std::abs(p[k] - static_cast<int>(std::lround(rgba[static_cast<std::size_t>(k)] * 255.0f))) > tolerance) return false;
  return true;
}

std::vector<Eigen::Vector2d> pixels_of_colour(const Rgba8Image& img, const std::array<float, 4>& rgba) {
  std::vector<Eigen::Vector2d> out;
  for (int y = 0; y < img.height_px; ++y)
    for (int x = 0; x < img.width_px; ++x)
      if (is_colour(img.pixel(x, y), rgba)) out.emplace_back(x + 0.5, y + 0.5);
  return out;
}

double distance_to_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

// With AVE_RENDER_TEST_OUT set, the images a test looked at are written there for people to see.
void keep_for_inspection(const Rgba8Image& img, const std::string& name) {
  const char* dir = std::getenv("AVE_RENDER_TEST_OUT");
  if (dir == nullptr || *dir == '\0') return;
  std::filesystem::create_directories(dir);
  write_png(std::filesystem::path(dir) / name, img);
}

class TrackRender : public RenderTest {
protected:
  void SetUp() override {
    RenderTest::SetUp();
    if (IsSkipped()) return;
    renderer.emplace(town().world);
  }
  Rgba8Image draw(const app::scene::TrackOverlay& tracks, const app::scene::TrackFilter& filter, const ViewCamera& camera,
                  bool depth_tested = true) {
    const auto shown = tracks.shown(filter);
    app::viewer::TrackPrimitives prims = app::viewer::track_primitives(shown, style);
    std::vector<OverlayMarker> markers = prims.markers_and_dots();
    for (auto& m : markers) m.depth_tested = depth_tested;
    renderer->set_overlay_lines(prims.lines);
    renderer->set_overlay_markers(markers);
    DrawOptions opt;
    opt.at_time_ns = filter.at_time_ns;
    return renderer->render_image(camera, opt);
  }
  Eigen::Vector3d lifted(const Eigen::Vector3d& p) const { return p + Eigen::Vector3d(0, 0, style.lift_m); }
  std::optional<SceneRenderer> renderer;
  app::viewer::TrackStyle style;
};

TEST_F(TrackRender, MarkersAtTheirObjectsAndLinesBetweenSightings) {
  const Town& t = town();
  const app::scene::TrackOverlay tracks = street_tracks(t);
  const ViewCamera cam = top_down(t);
  const Rgba8Image img = draw(tracks, {}, cam);
  keep_for_inspection(img, "tracks_top_down.png");

  const auto magenta = app::viewer::class_colour("person");
  const auto amber = app::viewer::class_colour("car");
  ASSERT_NE(magenta, amber);
  // The person's marker stands at its latest sighting: the diamond's centre stem + size/2 px
  // straight up the screen from where the point projects, its stem just above the point.
  const app::scene::Track& person = *tracks.find(1);
  const Eigen::Vector2d at = pixel_of(cam, lifted(person.sightings.back().p_W_m));
  const double head_up = style.marker_stem_px + 0.5 * style.marker_size_px;
  const auto px = [&](double x, double y) { return img.pixel(static_cast<int>(x), static_cast<int>(y)); };
  EXPECT_TRUE(is_colour(px(at.x(), at.y() - head_up), magenta)) << "diamond at " << at.transpose();
  EXPECT_TRUE(is_colour(px(at.x(), at.y() - 4), magenta)) << "stem";
  EXPECT_TRUE(is_colour(px(at.x() - 3, at.y() - head_up), magenta));
  EXPECT_TRUE(is_colour(px(at.x() + 3, at.y() - head_up), magenta));
  // The car's marker at its latest sighting, in the vehicles' colour.
  const Eigen::Vector2d car_at = pixel_of(cam, lifted(tracks.find(2)->sightings.back().p_W_m));
  EXPECT_TRUE(is_colour(px(car_at.x(), car_at.y() - head_up), amber)) << "car at " << car_at.transpose();

  // Every person-coloured pixel lies on the polyline through the projected sightings (within
  // the line's half width and its outline's rounding), on a sighting's dot or on the marker; the
  // line is drawn along each segment's middle.
  std::vector<Eigen::Vector2d> poly;
  for (const auto& s : person.sightings) poly.push_back(pixel_of(cam, lifted(s.p_W_m)));
  const auto pixels = pixels_of_colour(img, magenta);
  ASSERT_GT(pixels.size(), 100u);
  std::size_t on_line = 0, on_marker = 0, on_dot = 0, stray = 0;
  for (const auto& p : pixels) {
    double d = std::numeric_limits<double>::infinity(), to_sighting = d;
    for (std::size_t i = 0; i + 1 < poly.size(); ++i) d = std::min(d, distance_to_segment(p, poly[i], poly[i + 1]));
    for (const auto& v : poly) to_sighting = std::min(to_sighting, (p - v).norm());
    const Eigen::Vector2d rel = p - at;
    const bool marker = std::abs(rel.x()) <= 0.5 * style.marker_size_px + 1 && rel.y() <= 1 &&
                        rel.y() >= -(style.marker_stem_px + style.marker_size_px) - 1;
    if (d <= 0.5 * style.line_width_px + 1.0) ++on_line;
    else if (marker) ++on_marker;
    else if (to_sighting <= 0.5 * style.dot_size_px + 1.0) ++on_dot;
    else ++stray;
  }
  EXPECT_EQ(stray, 0u) << on_line << " on the line, " << on_marker << " on the marker, " << on_dot << " on dots";
  EXPECT_GT(on_marker, 100u);
  EXPECT_GT(on_dot, 4u);
  // A dot at each earlier sighting: wider than the line there.
  for (std::size_t i = 0; i + 1 < poly.size(); ++i) {
    const Eigen::Vector2d dir = (poly[i + 1] - poly[i]).normalized();
    const Eigen::Vector2d beside = poly[i] + 2.5 * Eigen::Vector2d(-dir.y(), dir.x());
    EXPECT_TRUE(is_colour(px(beside.x(), beside.y()), magenta)) << "dot of sighting " << i;
  }
  for (std::size_t i = 0; i + 1 < poly.size(); ++i) {
    const Eigen::Vector2d mid = 0.5 * (poly[i] + poly[i + 1]);
    EXPECT_TRUE(is_colour(px(mid.x(), mid.y()), magenta)) << "segment " << i << " at " << mid.transpose();
    // Away from the line: the town, not the track.
    const Eigen::Vector2d dir = (poly[i + 1] - poly[i]).normalized();
    const Eigen::Vector2d off = mid + 12.0 * Eigen::Vector2d(-dir.y(), dir.x());
    EXPECT_FALSE(is_colour(px(off.x(), off.y()), magenta));
  }
  // The segments' length on screen is filled: at least 2 px of line per px of length.
  double length = 0;
  for (std::size_t i = 0; i + 1 < poly.size(); ++i) length += (poly[i + 1] - poly[i]).norm();
  EXPECT_GT(static_cast<double>(on_line), 2.0 * length);
  if (HasFailure()) {  // for a person looking into it
    write_png(std::filesystem::current_path() / "tracks_top_actual.png", img);
    ADD_FAILURE() << "image: " << (std::filesystem::current_path() / "tracks_top_actual.png").string();
  }
}

TEST_F(TrackRender, FilteredOutClassesAndLaterSightingsAreNotDrawn) {
  const Town& t = town();
  const app::scene::TrackOverlay tracks = street_tracks(t);
  const ViewCamera cam = top_down(t);
  const auto magenta = app::viewer::class_colour("person");
  const auto amber = app::viewer::class_colour("car");
  app::scene::TrackFilter cars;
  cars.classes = std::set<std::string>{"car"};
  const Rgba8Image only_cars = draw(tracks, cars, cam);
  EXPECT_EQ(pixels_of_colour(only_cars, magenta).size(), 0u) << "a filtered-out class has no marker or line";
  EXPECT_GT(pixels_of_colour(only_cars, amber).size(), 100u);
  // The timeline at 25 s: the person's marker stands at its second sighting (20 s), the line
  // joins the first two only; the third sighting's place is empty.
  app::scene::TrackFilter at25;
  at25.at_time_ns = 25'000'000'000;
  const Rgba8Image then = draw(tracks, at25, cam);
  keep_for_inspection(then, "tracks_at_25s.png");
  const app::scene::Track& person = *tracks.find(1);
  const double head_up = style.marker_stem_px + 0.5 * style.marker_size_px;
  const Eigen::Vector2d second = pixel_of(cam, lifted(person.sightings[1].p_W_m));
  const Eigen::Vector2d third = pixel_of(cam, lifted(person.sightings[2].p_W_m));
  const auto px = [&](const Rgba8Image& img, double x, double y) {
    return img.pixel(static_cast<int>(x), static_cast<int>(y));
  };
  EXPECT_TRUE(is_colour(px(then, second.x(), second.y() - head_up), magenta));
  EXPECT_FALSE(is_colour(px(then, third.x(), third.y() - head_up), magenta));
  const Eigen::Vector2d late_mid = 0.5 * (second + third);
  EXPECT_FALSE(is_colour(px(then, late_mid.x(), late_mid.y()), magenta));
  // Nothing at all before anyone was seen.
  app::scene::TrackFilter before;
  before.at_time_ns = -1;
  const Rgba8Image none = draw(tracks, before, cam);
  EXPECT_EQ(pixels_of_colour(none, magenta).size() + pixels_of_colour(none, amber).size(), 0u);
}

TEST_F(TrackRender, AMarkerBehindABuildingIsHidden) {
  const Town& t = town();
  // The tallest building of the grid; a person 2 m beyond its north side, seen from the street
  // south of it at eye height: the building stands between them.
  Eigen::AlignedBox3d tallest;
  for (const auto& b : t.world.buildings) {
    Eigen::AlignedBox3d box;
    for (const auto& v : b.volumes)
      for (const auto& p : v.mesh.positions_m) box.extend(p);
    if (box.isEmpty() || std::abs(box.center().x()) > 100 || std::abs(box.center().y()) > 100) continue;
    if (tallest.isEmpty() || box.sizes().z() > tallest.sizes().z()) tallest = box;
  }
  ASSERT_FALSE(tallest.isEmpty());
  ASSERT_GT(tallest.sizes().z(), 8.0);
  const double cx = tallest.center().x();
  app::scene::Track hidden;
  hidden.track_id = 5;
  hidden.label = "person";
  hidden.object_class = "person";
  hidden.sightings.push_back({50, 0, true, t.on_ground(cx, tallest.max().y() + 2.0), std::nullopt, std::nullopt});
  const app::scene::TrackOverlay tracks({hidden});
  const Eigen::Vector3d eye = t.on_ground(cx, tallest.min().y() - 8.0) + Eigen::Vector3d(0, 0, 2.0);
  const ViewCamera cam = look_at(eye, lifted(hidden.sightings[0].p_W_m), W, H, 60.0);
  const auto magenta = app::viewer::class_colour("person");
  const Rgba8Image behind = draw(tracks, {}, cam);
  keep_for_inspection(behind, "tracks_behind_building.png");
  EXPECT_EQ(pixels_of_colour(behind, magenta).size(), 0u) << "the building hides the marker";
  // Not depth-tested: drawn over the building, where the point projects.
  const Rgba8Image xray = draw(tracks, {}, cam, false);
  keep_for_inspection(xray, "tracks_xray.png");
  EXPECT_GT(pixels_of_colour(xray, magenta).size(), 50u);
  const Eigen::Vector2d at = pixel_of(cam, lifted(hidden.sightings[0].p_W_m));
  const double head_y = at.y() - style.marker_stem_px - 0.5 * style.marker_size_px;
  EXPECT_TRUE(is_colour(xray.pixel(static_cast<int>(at.x()), static_cast<int>(head_y)), magenta));
  // Seen from above instead, the same marker is in the open street: drawn.
  EXPECT_GT(pixels_of_colour(draw(tracks, {}, top_down(t)), magenta).size(), 50u);
}

TEST_F(TrackRender, OverlayInputIsChecked) {
  OverlayLine bad_line;
  bad_line.points_W_m = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(std::nan(""), 0, 0)};
  EXPECT_THROW(renderer->set_overlay_lines({bad_line}), std::invalid_argument);
  OverlayLine wide;
  wide.width_px = 500;
  EXPECT_THROW(renderer->set_overlay_lines({wide}), std::invalid_argument);
  OverlayMarker m;
  m.size_px = 0;
  EXPECT_THROW(renderer->set_overlay_markers({m}), std::invalid_argument);
  m.size_px = 12;
  m.p_W_m.x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(renderer->set_overlay_markers({m}), std::invalid_argument);
}

} // namespace
} // namespace ave::app::render::test
