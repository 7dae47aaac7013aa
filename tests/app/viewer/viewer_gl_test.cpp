// The viewer with OpenGL: the window under a private Xvfb (screenshot against an offscreen
// render of the same view), headless snapshots with no DISPLAY, and the `ave view` command.
#include "ave/base/core/error.hpp"
#include "ave/app/render/gl_context.hpp"
#include "ave/app/render/scene_renderer.hpp"
#include "ave/app/scene/queue_source.hpp"
#include "ave/app/viewer/camera_controller.hpp"
#include "ave/app/viewer/viewer.hpp"
#include "viewer_fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

namespace {

using namespace ave::app::viewer::test;
namespace fs = std::filesystem;

// Mean absolute difference per channel (RGB) and the fraction of pixels differing by more
// than 48 in any channel.
struct ImageDiff {
  double mean = 0, outliers = 0;
};
ImageDiff compare(const ave::app::render::Rgba8Image& a, const ave::app::render::Rgba8Image& b) {
  ImageDiff d;
  std::size_t out = 0;
  double sum = 0;
  for (int y = 0; y < a.height_px; ++y)
    for (int x = 0; x < a.width_px; ++x) {
      int worst = 0;
      for (int c = 0; c < 3; ++c) {
        const int diff = std::abs(a.pixel(x, y)[c] - b.pixel(x, y)[c]);
        sum += diff;
        worst = std::max(worst, diff);
      }
      out += worst > 48 ? 1 : 0;
    }
  const double n = static_cast<double>(a.width_px) * a.height_px;
  d.mean = sum / (3 * n);
  d.outliers = static_cast<double>(out) / n;
  return d;
}

class ViewerGl : public ::testing::Test {
protected:
  void SetUp() override {
    world_ = make_test_world();
    world_file_ = scratch_ / "town.aveworld";
    ave::world::files::write_world_cache(world_, world_file_);
  }
  // Two cameras: south-west of the centre looking north-east, and south looking north.
  std::vector<std::int64_t> add_store() {
    db_ = scratch_ / "ave.db";
    return make_store(db_, scratch_.path(), world_,
                      {{Eigen::Vector2d(-70, -70), 45.0}, {Eigen::Vector2d(0, -90), 0.0}});
  }
  ave::test::ScratchDir scratch_;
  ave::world::model::WorldModel world_;
  fs::path world_file_, db_;
};

// Renders a view offscreen with the renderer alone, the reference for the window's screenshot.
std::optional<ave::app::render::Rgba8Image> offscreen_reference(const ave::world::model::WorldModel& world, int w, int h,
                                                           std::string& why) {
  try {
    ave::app::render::OffscreenContext ctx = ave::app::render::OffscreenContext::create();
    ave::app::render::SceneRenderer r(world);
    const ave::app::render::ViewCamera cam = ave::app::viewer::initial_view(ave::app::viewer::area_of_interest(world), w, h);
    return r.render_image(cam, ave::app::render::DrawOptions{});
  } catch (const ave::app::render::RenderError& e) {
    why = e.what();
    return std::nullopt;
  }
}

TEST_F(ViewerGl, WindowUnderXvfbShowsTheWorld) {
  const Xvfb xvfb;
  if (!xvfb.display()) GTEST_SKIP() << xvfb.reason();
  const ScopedEnv display("DISPLAY", *xvfb.display());
  const ScopedEnv wayland("WAYLAND_DISPLAY", std::nullopt);
  ave::app::viewer::ViewerOptions o;
  o.world_file = world_file_;
  o.no_ui = true;
  o.vsync = false;
  o.window_width_px = 640;
  o.window_height_px = 360;
  o.max_frames = 4;
  o.screenshot = scratch_ / "shot.png";
  const ave::app::viewer::ViewerResult r = ave::app::viewer::run_viewer(o);
  ASSERT_TRUE(r.windowed) << "the window could not be opened on " << *xvfb.display();
  EXPECT_EQ(r.displayed_frames, 4);
  ASSERT_TRUE(r.screenshot);
  keep_for_inspection(*o.screenshot, "window_no_ui.png");
  const ave::app::render::Rgba8Image shot = ave::app::render::read_image(*o.screenshot);
  ASSERT_EQ(shot.width_px, 640);
  ASSERT_EQ(shot.height_px, 360);
  // Buildings and terrain fill much of the fit view; the sky the rest.
  const double ground = non_sky_fraction(shot);
  EXPECT_GT(ground, 0.2);
  EXPECT_LT(ground, 0.995);
  // The centre of the view is the centre of the area: a building or the ground, not sky.
  const std::uint8_t* c = shot.pixel(320, 180);
  EXPECT_FALSE(std::abs(c[0] - 158) <= 6 && std::abs(c[1] - 189) <= 6 && std::abs(c[2] - 219) <= 6);
  // And it is what the renderer draws offscreen for the same camera.
  std::string why;
  const auto ref = offscreen_reference(world_, 640, 360, why);
  if (!ref) GTEST_SKIP() << "no offscreen context to compare with: " << why;
  ave::app::render::write_png(scratch_ / "reference.png", *ref);
  keep_for_inspection(scratch_ / "reference.png", "window_reference.png");
  const ImageDiff d = compare(shot, *ref);
  EXPECT_LT(d.mean, 6.0);
  EXPECT_LT(d.outliers, 0.03);
}

TEST_F(ViewerGl, WindowWithPanelsProjectsTheStoresPhotos) {
  const Xvfb xvfb;
  if (!xvfb.display()) GTEST_SKIP() << xvfb.reason();
  const ScopedEnv display("DISPLAY", *xvfb.display());
  add_store();
  ave::app::viewer::ViewerOptions o;
  o.world_file = world_file_;
  o.database = db_;
  o.vsync = false;
  o.window_width_px = 800;
  o.window_height_px = 600;
  o.max_frames = 3;
  o.screenshot = scratch_ / "ui.png";
  const ave::app::viewer::ViewerResult r = ave::app::viewer::run_viewer(o);
  ASSERT_TRUE(r.windowed);
  EXPECT_EQ(r.projectors, 2u);  // both photos arrived within the first displayed frame
  keep_for_inspection(*o.screenshot, "window_ui.png");
  const ave::app::render::Rgba8Image shot = ave::app::render::read_image(*o.screenshot);
  ASSERT_EQ(shot.width_px, 800);
  // The ImGui panel sits at the top left (dark background), the world elsewhere.
  std::size_t dark = 0;
  for (int y = 40; y < 200; ++y)
    for (int x = 20; x < 200; ++x) {
      const std::uint8_t* p = shot.pixel(x, y);
      dark += (p[0] < 70 && p[1] < 70 && p[2] < 90) ? 1 : 0;
    }
  EXPECT_GT(dark, 160u * 180u / 3);
  EXPECT_GT(non_sky_fraction(shot), 0.2);
}

TEST_F(ViewerGl, TourAndKioskRunUnattended) {
  const Xvfb xvfb;
  if (!xvfb.display()) GTEST_SKIP() << xvfb.reason();
  const ScopedEnv display("DISPLAY", *xvfb.display());
  add_store();
  ave::app::viewer::ViewerOptions o;
  o.world_file = world_file_;
  o.database = db_;
  o.kiosk = true;  // fullscreen on Xvfb's only monitor (1280x720), tour, no UI
  o.vsync = false;
  o.max_frames = 3;
  o.screenshot = scratch_ / "kiosk.png";
  const ave::app::viewer::ViewerResult r = ave::app::viewer::run_viewer(o);
  ASSERT_TRUE(r.windowed);
  keep_for_inspection(*o.screenshot, "kiosk.png");
  const ave::app::render::Rgba8Image shot = ave::app::render::read_image(*o.screenshot);
  EXPECT_EQ(shot.width_px, 1280);
  EXPECT_EQ(shot.height_px, 720);
  EXPECT_GT(non_sky_fraction(shot), 0.05);
  // One borderless window spanning the monitors (Xvfb has one: 1280x720 at the origin).
  o.kiosk = false;
  o.span = true;
  o.no_ui = true;
  o.tour = true;
  o.screenshot = scratch_ / "span.png";
  const ave::app::viewer::ViewerResult rs = ave::app::viewer::run_viewer(o);
  ASSERT_TRUE(rs.windowed);
  const ave::app::render::Rgba8Image span = ave::app::render::read_image(*o.screenshot);
  EXPECT_EQ(span.width_px, 1280);
  EXPECT_EQ(span.height_px, 720);
  o.span = false;
  // A monitor that does not exist is an input error, not a crash.
  o.kiosk = false;
  o.fullscreen = true;
  o.monitor = 3;
  EXPECT_THROW(ave::app::viewer::run_viewer(o), ave::base::core::InputError);
}

// A source whose one frame arrives on a chosen poll; it counts the polls.
class LateSource final : public ave::app::scene::FrameSource {
public:
  LateSource(ave::app::scene::PosedFrame frame, int arrives_on_poll) : frame_(std::move(frame)), arrives_(arrives_on_poll) {}
  std::vector<ave::app::scene::PosedFrame> poll() override {
    ++polls_;
    if (polls_ == arrives_) return {frame_};
    return {};
  }
  std::string describe() const override { return "test source"; }
  int polls() const { return polls_; }

private:
  ave::app::scene::PosedFrame frame_;
  int arrives_;
  int polls_ = 0;
};

TEST_F(ViewerGl, AFrameShowsInTheDisplayedFrameItArrivesIn) {
  const Xvfb xvfb;
  if (!xvfb.display()) GTEST_SKIP() << xvfb.reason();
  const ScopedEnv display("DISPLAY", *xvfb.display());
  const fs::path photo = scratch_ / "live.png";
  ave::app::render::write_png(photo, checkerboard(320, 240));
  ave::app::scene::PosedFrame f;
  f.frame_id = 77;
  f.time_ns = 5'000'000'000;
  f.image_path = photo;
  f.intrinsics = ave::world::camera::CameraIntrinsics::from_hfov(320, 240, 60.0);
  f.pose.p_W_m = Eigen::Vector3d(-70, -70, 1.7);
  f.pose.q_W_C = ave::app::viewer::look_rotation(Eigen::Vector3d(1, 1, 0.1));
  f.pose_kind = ave::app::scene::PoseKind::ekf;
  ave::app::viewer::ViewerOptions o;
  o.world_file = world_file_;
  o.no_ui = true;
  o.vsync = false;
  o.window_width_px = 640;
  o.window_height_px = 360;
  o.max_frames = 3;
  o.screenshot = scratch_ / "live_shot.png";
  // It arrives on the third poll, before the third (last) displayed frame is drawn.
  LateSource late(f, 3);
  const auto r = ave::app::viewer::run_viewer(o, late);
  ASSERT_TRUE(r.windowed);
  EXPECT_EQ(late.polls(), 3);  // once per displayed frame
  EXPECT_EQ(r.projectors, 1u);
  keep_for_inspection(*o.screenshot, "live_arrival.png");
  const std::size_t with = checker_pixels(ave::app::render::read_image(*o.screenshot));
  // The same frame arriving after the last displayed frame: not on screen.
  LateSource never(f, 4);
  o.screenshot = scratch_ / "no_frame.png";
  const auto r2 = ave::app::viewer::run_viewer(o, never);
  EXPECT_EQ(r2.projectors, 0u);
  const std::size_t without = checker_pixels(ave::app::render::read_image(*o.screenshot));
  EXPECT_GT(with, without + 200) << "the projection is not visible in the frame it arrived in";
  // The daemon's queue source goes through the same interface.
  ave::app::scene::QueueFrameSource queue("live test");
  queue.push(f);
  o.max_frames = 1;
  EXPECT_EQ(ave::app::viewer::run_viewer(o, queue).projectors, 1u);
}

TEST_F(ViewerGl, HeadlessSnapshotsWithoutADisplay) {
  const ScopedEnv display("DISPLAY", std::nullopt);
  const ScopedEnv wayland("WAYLAND_DISPLAY", std::nullopt);
  const auto ids = add_store();
  ave::app::viewer::ViewerOptions o;
  o.world_file = world_file_;
  o.database = db_;
  o.snapshot_width_px = 480;
  o.snapshot_height_px = 270;
  // No display and nowhere to write snapshots: a clear input error.
  EXPECT_THROW(ave::app::viewer::run_viewer(o), ave::base::core::InputError);
  o.snapshot_dir = scratch_ / "snaps";
  ave::app::viewer::ViewerResult r;
  try {
    r = ave::app::viewer::run_viewer(o);
  } catch (const ave::app::render::RenderError& e) {
    GTEST_SKIP() << "no offscreen OpenGL context: " << e.what();
  }
  EXPECT_FALSE(r.windowed);
  ASSERT_EQ(r.snapshots.files.size(), 3u);
  EXPECT_EQ(r.snapshots.files[0], *o.snapshot_dir / "fit.png");
  EXPECT_EQ(r.snapshots.files[1], *o.snapshot_dir / ("camera_" + std::to_string(ids[0]) + ".png"));
  EXPECT_EQ(r.snapshots.files[2], *o.snapshot_dir / ("camera_" + std::to_string(ids[1]) + ".png"));
  EXPECT_EQ(r.snapshots.projectors, 2u);
  for (const auto& f : r.snapshots.files) keep_for_inspection(f, "snapshot_" + f.filename().string());
  const auto fit = ave::app::render::read_image(r.snapshots.files[0]);
  EXPECT_EQ(fit.width_px, 480);
  EXPECT_EQ(fit.height_px, 270);
  EXPECT_GT(non_sky_fraction(fit), 0.2);
  // A camera view keeps its photo's aspect (320x240 -> 480x360) and shows its own projection:
  // the checkerboard's orange and blue squares on the buildings it faces.
  const auto cam = ave::app::render::read_image(r.snapshots.files[1]);
  EXPECT_EQ(cam.width_px, 480);
  EXPECT_EQ(cam.height_px, 360);
  std::size_t orange = 0, blue = 0;
  for (int y = 0; y < cam.height_px; ++y)
    for (int x = 0; x < cam.width_px; ++x) {
      const std::uint8_t* p = cam.pixel(x, y);
      orange += (p[0] > 170 && p[2] < 90) ? 1 : 0;
      blue += (p[2] > 150 && p[0] < 80) ? 1 : 0;
    }
  const double n = 480.0 * 360.0;
  EXPECT_GT(static_cast<double>(orange) / n, 0.1);
  EXPECT_GT(static_cast<double>(blue) / n, 0.1);
}

TEST_F(ViewerGl, ViewCommandWritesSnapshots) {
  const fs::path ave_cli = AVE_CLI_PATH;
  if (!fs::exists(ave_cli)) GTEST_SKIP() << ave_cli << " is not built";
  if (ave::test::run_process({ave_cli.string(), "view", "--help"}).exit_code != 0)
    GTEST_SKIP() << "`ave view` is not registered in " << ave_cli;
  add_store();
  const fs::path dir = scratch_ / "cli_snaps";
  const auto r = ave::test::run_process({"env", "-u", "DISPLAY", "-u", "WAYLAND_DISPLAY", ave_cli.string(), "view",
                                         "--world", world_file_.string(), "--db", db_.string(), "--snapshot-dir",
                                         dir.string(), "--snapshot-size", "320x180"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "fit.png"));
  EXPECT_NE(r.out.find("fit.png"), std::string::npos);
  // Exit codes: a missing world is bad input (3); no display and no --snapshot-dir too.
  EXPECT_EQ(ave::test::run_process({ave_cli.string(), "view", "--world", (scratch_ / "none.aveworld").string(),
                                    "--snapshot-dir", dir.string()})
                .exit_code,
            3);
  EXPECT_EQ(ave::test::run_process({"env", "-u", "DISPLAY", "-u", "WAYLAND_DISPLAY", ave_cli.string(), "view",
                                    "--world", world_file_.string()})
                .exit_code,
            3);
  EXPECT_EQ(ave::test::run_process({ave_cli.string(), "view", "--world", world_file_.string(), "--frames", "0"}).exit_code, 2);
}

} // namespace
