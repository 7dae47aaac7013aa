// The viewer's live mode: a Publisher in the test (the daemon's side) sends a posed frame whose
// image is a PNG in a scratch directory; the viewer, fed through LiveFrameSource over a unix
// socket, shows it projected in the displayed frame whose poll returned it. And `ave view --live`.
#include "ave/base/core/error.hpp"
#include "ingest/publish/publisher.hpp"
#include "ave/app/render/image.hpp"
#include "ave/app/scene/live_source.hpp"
#include "ave/app/viewer/camera_controller.hpp"
#include "ave/app/viewer/viewer.hpp"
#include "viewer_fixture.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace {

using namespace ave::app::viewer::test;
namespace fs = std::filesystem;
namespace pub = ave::ingest::publish;
using namespace std::chrono_literals;

template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout = 10s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred();
}

// Wraps the live source. On poll number `publish_on` it has the daemon publish the frame and then
// polls the live source until the frame has come through the socket, so the frame's arrival at
// poll is known exactly: that poll, and the displayed frame drawn right after it.
class ArrivalProbe final : public ave::app::scene::FrameSource {
public:
  ArrivalProbe(ave::app::scene::LiveFrameSource& live, pub::Publisher& daemon, pub::PublishedFrame frame, int publish_on)
      : live_(live), daemon_(daemon), frame_(std::move(frame)), publish_on_(publish_on) {}
  std::vector<ave::app::scene::PosedFrame> poll() override {
    ++polls_;
    std::vector<ave::app::scene::PosedFrame> out = live_.poll();
    if (polls_ == publish_on_) {
      daemon_.publish(frame_);
      const auto deadline = std::chrono::steady_clock::now() + 10s;
      while (out.empty() && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(1ms);
        out = live_.poll();
      }
    }
    if (!out.empty()) arrived_on_ = polls_;
    return out;
  }
  std::string describe() const override { return live_.describe(); }
  int polls() const { return polls_; }
  int arrived_on() const { return arrived_on_; }

private:
  ave::app::scene::LiveFrameSource& live_;
  pub::Publisher& daemon_;
  pub::PublishedFrame frame_;
  int publish_on_;
  int polls_ = 0, arrived_on_ = 0;
};

class ViewerLive : public ::testing::Test {
protected:
  void SetUp() override {
    world_ = make_test_world();
    world_file_ = scratch_ / "town.aveworld";
    ave::world::files::write_world_cache(world_, world_file_);
    photo_ = scratch_ / "live_frame.png";
    ave::app::render::write_png(photo_, checkerboard(320, 240));
    socket_ = scratch_ / "aved.sock";
  }
  pub::PublisherOptions daemon_options() const {
    pub::PublisherOptions o;
    o.unix_socket = socket_;
    o.hello.daemon_version = "test";
    o.hello.store_path = (scratch_ / "ave.db").string();
    o.hello.world = pub::WorldInfo{"town", world_.anchor.lat_deg, world_.anchor.lon_deg, 0, world_.anchor.utm_zone,
                                   world_.anchor.northern_hemisphere};
    return o;
  }
  // South-west of the centre, 1.7 m up, looking north-east at the buildings.
  pub::PublishedFrame frame() const {
    pub::PublishedFrame f;
    f.frame_id = 77;
    f.session_id = 1;
    f.device = "phone-1";
    f.host_ns = 5'000'000'000;
    f.utc_ns = 1'700'000'000'000'000'000;
    f.image_path = photo_.string();
    f.image_sha256 = std::string(64, '0');
    f.width_px = 320;
    f.height_px = 240;
    f.encoding = "png";
    const auto k = ave::world::camera::CameraIntrinsics::from_hfov(320, 240, 60.0);
    f.fx_px = k.fx_px;
    f.fy_px = k.fy_px;
    f.cx_px = k.cx_px;
    f.cy_px = k.cy_px;
    f.p_W_m = {-70, -70, 1.7};
    const Eigen::Quaterniond q = ave::app::viewer::look_rotation(Eigen::Vector3d(1, 1, 0.1));
    f.q_W_C = {q.w(), q.x(), q.y(), q.z()};
    f.pose_source = "ekf";
    return f;
  }
  ave::app::viewer::ViewerOptions viewer_options(const std::string& shot) const {
    ave::app::viewer::ViewerOptions o;
    o.world_file = world_file_;
    o.no_ui = true;
    o.vsync = false;
    o.window_width_px = 640;
    o.window_height_px = 360;
    o.max_frames = 3;
    o.screenshot = scratch_ / shot;
    return o;
  }
  ave::test::ScratchDir scratch_;
  ave::world::model::WorldModel world_;
  fs::path world_file_, photo_, socket_;
};

TEST_F(ViewerLive, APublishedFrameShowsInTheDisplayedFrameItArrivesIn) {
  const Xvfb xvfb;
  if (!xvfb.display()) GTEST_SKIP() << xvfb.reason();
  const ScopedEnv display("DISPLAY", *xvfb.display());
  const ScopedEnv wayland("WAYLAND_DISPLAY", std::nullopt);
  pub::Publisher daemon(daemon_options());
  ave::app::scene::LiveSourceOptions lo;
  lo.endpoint = socket_.string();
  lo.world = world_.anchor;
  ave::app::scene::LiveFrameSource live(lo);
  ASSERT_TRUE(wait_until([&] { return daemon.stats().subscribed == 1; }));

  // Published at the third (last) poll: it arrives there and is on the last displayed frame.
  ave::app::viewer::ViewerOptions o = viewer_options("live_arrival.png");
  ArrivalProbe on_last(live, daemon, frame(), 3);
  const auto r = ave::app::viewer::run_viewer(o, on_last);
  ASSERT_TRUE(r.windowed) << "the window could not be opened on " << *xvfb.display();
  EXPECT_EQ(on_last.polls(), 3);  // once per displayed frame
  ASSERT_EQ(on_last.arrived_on(), 3) << "the frame did not come through the socket";
  EXPECT_EQ(r.projectors, 1u);
  const std::size_t with = checker_pixels(ave::app::render::read_image(*o.screenshot));

  // Never published while this viewer runs: not on screen.
  o.screenshot = scratch_ / "live_none.png";
  ArrivalProbe never(live, daemon, frame(), 4);
  const auto r2 = ave::app::viewer::run_viewer(o, never);
  EXPECT_EQ(never.arrived_on(), 0);
  EXPECT_EQ(r2.projectors, 0u);
  const std::size_t without = checker_pixels(ave::app::render::read_image(*o.screenshot));
  EXPECT_GT(with, without + 200) << "the live frame is not visible in the displayed frame it arrived in (" << with
                                 << " checker pixels with it, " << without << " without)";
  EXPECT_EQ(live.counters().accepted, 1u);
  EXPECT_EQ(live.counters().invalid, 0u);
  std::printf("checker pixels: %zu with the live frame, %zu without\n", with, without);
}

TEST_F(ViewerLive, ViewCommandTakesTheLiveStream) {
  const fs::path ave_cli = AVE_CLI_PATH;
  if (!fs::exists(ave_cli)) GTEST_SKIP() << ave_cli << " is not built";
  const auto help = ave::test::run_process({ave_cli.string(), "view", "--help"});
  if (help.exit_code != 0 || help.out.find("--live") == std::string::npos)
    GTEST_SKIP() << "`ave view --live` is not in " << ave_cli;
  // Bad live options are bad input (3): an endpoint that is no endpoint, a token file without
  // --live, a token file that is not there.
  EXPECT_EQ(ave::test::run_process({ave_cli.string(), "view", "--world", world_file_.string(), "--live", "nowhere"})
                .exit_code,
            3);
  EXPECT_EQ(ave::test::run_process({ave_cli.string(), "view", "--world", world_file_.string(), "--token-file",
                                    (scratch_ / "t").string()})
                .exit_code,
            3);
  EXPECT_EQ(ave::test::run_process({ave_cli.string(), "view", "--world", world_file_.string(), "--live",
                                    "127.0.0.1:9", "--token-file", (scratch_ / "missing").string()})
                .exit_code,
            3);
  const Xvfb xvfb;
  if (!xvfb.display()) GTEST_SKIP() << xvfb.reason();
  // The daemon keeps its last frame for late subscribers: the viewer connects, gets it, shows it.
  pub::PublisherOptions po = daemon_options();
  po.replay_frames = 4;
  pub::Publisher daemon(po);
  ASSERT_TRUE(daemon.publish(frame()));
  const fs::path shot = scratch_ / "cli_live.png";
  // Leak checking is off for this child only: Mesa's GLX/llvmpipe teardown in a windowed process
  // leaves two 56-byte thread-exit records (seen with `ave view` and no --live at all); the
  // in-process viewer tests keep LeakSanitizer on for AVE's own code.
  const auto r = ave::test::run_process({"env", "-u", "WAYLAND_DISPLAY", "DISPLAY=" + *xvfb.display(),
                                         "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1", ave_cli.string(),
                                         "view", "--world", world_file_.string(), "--live", socket_.string(), "--no-ui",
                                         "--no-vsync", "--size", "640x360", "--frames", "120", "--screenshot",
                                         shot.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GE(daemon.stats().connections_accepted, 1u);
  EXPECT_GT(checker_pixels(ave::app::render::read_image(shot)), 200u) << "the replayed frame is not on screen";
}

} // namespace
