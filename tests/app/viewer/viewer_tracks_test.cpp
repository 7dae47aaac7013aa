// Tracks in the viewer with OpenGL: the store's tracks in the headless snapshots and in the
// window (a tracker writing to the store while the window is open), class filters from
// ViewerOptions and `ave view --classes`.
#include "ave/app/render/gl_context.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ave/app/viewer/camera_controller.hpp"
#include "ave/app/viewer/track_drawing.hpp"
#include "ave/app/viewer/viewer.hpp"
#include "ingest/store/world_records.hpp"
#include "viewer_fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace {

using namespace ave::app::viewer::test;
namespace fs = std::filesystem;

constexpr int W = 640, H = 360;
constexpr std::int64_t t0 = 1'700'000'000'000'000'000;

// Ground points (z = 0) seen at fractions of the fit view's width and height: in view by
// construction, south of the buildings.
std::vector<Eigen::Vector3d> ground_points_in_view(const ave::world::model::WorldModel& world) {
  const ave::app::render::ViewCamera cam = ave::app::viewer::initial_view(ave::app::viewer::area_of_interest(world), W, H);
  std::vector<Eigen::Vector3d> out;
  for (const auto& [fx, fy] : {std::pair{0.3, 0.9}, std::pair{0.5, 0.88}, std::pair{0.7, 0.9}}) {
    const Eigen::Vector3d ray_W = cam.pose.q_W_C * cam.intrinsics.unproject(Eigen::Vector2d(fx * W, fy * H));
    const double t = -cam.pose.p_W_m.z() / ray_W.z();
    out.push_back(cam.pose.p_W_m + t * ray_W);
  }
  return out;
}

// Adds one track with these sightings (a second apart, UTC) to the store, in one transaction.
void add_track(const fs::path& db, const ave::world::model::WorldModel& world, const std::string& label,
               const std::vector<Eigen::Vector3d>& points) {
  ave::ingest::store::Store s = ave::ingest::store::Store::open(db);
  const std::int64_t world_id = ave::ingest::store::ensure_world_record(s, world.anchor, "town");
  ave::ingest::store::Transaction tx(s);
  ave::ingest::store::SessionRecord session;
  session.kind = ave::ingest::store::SessionKind::live;
  session.started_utc_ns = t0;
  ave::ingest::store::TrackRecord t;
  t.session_id = s.add_session(session);
  t.label = label;
  const std::int64_t id = s.add_track(t);
  for (std::size_t i = 0; i < points.size(); ++i) {
    ave::ingest::store::TrackPointRecord p;
    p.track_id = id;
    p.world_id = world_id;
    p.utc_ns = t0 + static_cast<std::int64_t>(i) * 1'000'000'000;
    p.p_W_m = {points[i].x(), points[i].y(), points[i].z()};
    s.add_track_point(p);
  }
  tx.commit();
}

std::size_t colour_pixels(const ave::app::render::Rgba8Image& img, const std::array<float, 4>& rgba) {
  std::size_t n = 0;
  for (int y = 0; y < img.height_px; ++y)
    for (int x = 0; x < img.width_px; ++x) {
      const std::uint8_t* p = img.pixel(x, y);
      bool same = true;
      for (int k = 0; k < 3; ++k)
        same = same && std::abs(p[k] - static_cast<int>(std::lround(rgba[static_cast<std::size_t>(k)] * 255.0f))) <= 8;
      n += same ? 1 : 0;
    }
  return n;
}

// Whether the marker of a sighting at p_W is where the fit view puts it: its diamond's centre
// stem + size/2 px above the (lifted) point's pixel.
bool marker_at(const ave::app::render::Rgba8Image& img, const ave::world::model::WorldModel& world, const Eigen::Vector3d& p_W,
               const std::array<float, 4>& rgba) {
  const ave::app::render::ViewCamera cam =
      ave::app::viewer::initial_view(ave::app::viewer::area_of_interest(world), img.width_px, img.height_px);
  const ave::app::viewer::TrackStyle style;
  const auto px = cam.intrinsics.project(cam.pose.to_camera(p_W + Eigen::Vector3d(0, 0, style.lift_m)));
  if (!px) return false;
  const int x = static_cast<int>(px->x()), y = static_cast<int>(px->y() - style.marker_stem_px - 0.5 * style.marker_size_px);
  if (x < 0 || y < 0 || x >= img.width_px || y >= img.height_px) return false;
  const std::uint8_t* p = img.pixel(x, y);
  for (int k = 0; k < 3; ++k)
    if (std::abs(p[k] - static_cast<int>(std::lround(rgba[static_cast<std::size_t>(k)] * 255.0f))) > 8) return false;
  return true;
}

class ViewerTracks : public ::testing::Test {
protected:
  void SetUp() override {
    world_ = make_test_world();
    world_file_ = scratch_ / "town.aveworld";
    ave::world::files::write_world_cache(world_, world_file_);
    db_ = scratch_ / "ave.db";
    ave::ingest::store::Store::open(db_);  // an empty store
    walk_ = ground_points_in_view(world_);
    for (const auto& p : walk_) {
      // Not inside a building of the test world (20 m boxes at -40, 0, 40).
      const bool in_x = std::abs(std::remainder(p.x(), 40.0)) < 10.5 && std::abs(p.x()) < 50.5;
      const bool in_y = std::abs(std::remainder(p.y(), 40.0)) < 10.5 && std::abs(p.y()) < 50.5;
      ASSERT_FALSE(in_x && in_y) << p.transpose();
    }
  }
  ave::test::ScratchDir scratch_;
  ave::world::model::WorldModel world_;
  fs::path world_file_, db_;
  std::vector<Eigen::Vector3d> walk_;
};

TEST_F(ViewerTracks, SnapshotsShowTheStoresTracks) {
  const ScopedEnv display("DISPLAY", std::nullopt);
  const ScopedEnv wayland("WAYLAND_DISPLAY", std::nullopt);
  add_track(db_, world_, "person", walk_);
  ave::app::viewer::ViewerOptions o;
  o.world_file = world_file_;
  o.database = db_;
  o.snapshot_width_px = W;
  o.snapshot_height_px = H;
  o.snapshot_dir = scratch_ / "snaps";
  ave::app::viewer::ViewerResult r;
  try {
    r = ave::app::viewer::run_viewer(o);
  } catch (const ave::app::render::RenderError& e) {
    GTEST_SKIP() << "no offscreen OpenGL context: " << e.what();
  }
  EXPECT_EQ(r.snapshots.tracks_shown, 1u);
  const auto magenta = ave::app::viewer::class_colour("person");
  keep_for_inspection(r.snapshots.files.at(0), "tracks_fit.png");
  const auto fit = ave::app::render::read_image(r.snapshots.files.at(0));
  EXPECT_TRUE(marker_at(fit, world_, walk_.back(), magenta)) << "the marker stands at the latest sighting";
  EXPECT_FALSE(marker_at(fit, world_, walk_.front(), magenta));
  EXPECT_GT(colour_pixels(fit, magenta), 200u);  // marker and line
  // Only cars: the person is not drawn. No tracks at all: neither.
  o.track_classes = std::set<std::string>{"car"};
  o.snapshot_dir = scratch_ / "cars";
  r = ave::app::viewer::run_viewer(o);
  EXPECT_EQ(r.snapshots.tracks_shown, 0u);
  EXPECT_EQ(colour_pixels(ave::app::render::read_image(r.snapshots.files.at(0)), magenta), 0u);
  o.track_classes.reset();
  o.tracks = false;
  o.snapshot_dir = scratch_ / "off";
  r = ave::app::viewer::run_viewer(o);
  EXPECT_EQ(colour_pixels(ave::app::render::read_image(r.snapshots.files.at(0)), magenta), 0u);
}

// A frame source that, on one poll, writes a track into the store through its own connection:
// a tracker working beside the open viewer.
class TrackerAlongside final : public ave::app::scene::FrameSource {
public:
  TrackerAlongside(std::function<void()> write, int on_poll) : write_(std::move(write)), on_(on_poll) {}
  std::vector<ave::app::scene::PosedFrame> poll() override {
    if (++polls_ == on_) write_();
    return {};
  }
  std::string describe() const override { return "tracker test source"; }

private:
  std::function<void()> write_;
  int on_;
  int polls_ = 0;
};

TEST_F(ViewerTracks, TheWindowFollowsTracksWrittenWhileItIsOpen) {
  const Xvfb xvfb;
  if (!xvfb.display()) GTEST_SKIP() << xvfb.reason();
  const ScopedEnv display("DISPLAY", *xvfb.display());
  const ScopedEnv wayland("WAYLAND_DISPLAY", std::nullopt);
  ave::app::viewer::ViewerOptions o;
  o.world_file = world_file_;
  o.database = db_;
  o.no_ui = true;
  o.vsync = false;
  o.window_width_px = W;
  o.window_height_px = H;
  o.max_frames = 4;
  o.tracks_refresh_s = 1e-3;  // re-read the store every displayed frame
  o.screenshot = scratch_ / "tracks.png";
  const auto magenta = ave::app::viewer::class_colour("person");
  // Written before the third displayed frame: on screen in the fourth (the last).
  TrackerAlongside tracker([&] { add_track(db_, world_, "person", walk_); }, 2);
  const ave::app::viewer::ViewerResult r = ave::app::viewer::run_viewer(o, tracker);
  ASSERT_TRUE(r.windowed) << "the window could not be opened on " << *xvfb.display();
  keep_for_inspection(*o.screenshot, "tracks_window.png");
  const auto shot = ave::app::render::read_image(*o.screenshot);
  EXPECT_TRUE(marker_at(shot, world_, walk_.back(), magenta));
  EXPECT_GT(colour_pixels(shot, magenta), 200u);
  // With the panels (the Tracks panel lists it) and --classes car: the person is not drawn.
  o.no_ui = false;
  o.track_classes = std::set<std::string>{"car"};
  o.screenshot = scratch_ / "cars.png";
  TrackerAlongside idle([] {}, 1);
  ASSERT_TRUE(ave::app::viewer::run_viewer(o, idle).windowed);
  keep_for_inspection(*o.screenshot, "tracks_window_ui_cars.png");
  EXPECT_EQ(colour_pixels(ave::app::render::read_image(*o.screenshot), magenta), 0u);
}

TEST_F(ViewerTracks, ViewCommandFiltersClasses) {
  const fs::path ave_cli = AVE_CLI_PATH;
  if (!fs::exists(ave_cli)) GTEST_SKIP() << ave_cli << " is not built";
  add_track(db_, world_, "person", walk_);
  const auto magenta = ave::app::viewer::class_colour("person");
  const auto snap = [&](const std::string& name, std::vector<std::string> extra) {
    const fs::path dir = scratch_ / name;
    std::vector<std::string> cmd{"env", "-u", "DISPLAY", "-u", "WAYLAND_DISPLAY", ave_cli.string(), "view", "--world",
                                 world_file_.string(), "--db", db_.string(), "--snapshot-dir", dir.string(),
                                 "--snapshot-size", std::to_string(W) + "x" + std::to_string(H)};
    cmd.insert(cmd.end(), extra.begin(), extra.end());
    const auto r = ave::test::run_process(cmd);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return ave::app::render::read_image(dir / "fit.png");
  };
  const auto all = snap("all", {});
  EXPECT_TRUE(marker_at(all, world_, walk_.back(), magenta));
  EXPECT_EQ(colour_pixels(snap("cars", {"--classes", "car,bus"}), magenta), 0u);
  EXPECT_GT(colour_pixels(snap("people", {"--classes", "Person"}), magenta), 200u);
  EXPECT_EQ(colour_pixels(snap("none", {"--no-tracks"}), magenta), 0u);
  const auto printed = ave::test::run_process({ave_cli.string(), "view", "--world", world_file_.string(), "--classes",
                                               "car", "--track-session", "3", "--print-options"});
  EXPECT_EQ(printed.exit_code, 0) << printed.err;
  EXPECT_NE(printed.out.find("track_classes = car"), std::string::npos) << printed.out;
  EXPECT_NE(printed.out.find("track_session = 3"), std::string::npos) << printed.out;
}

} // namespace
