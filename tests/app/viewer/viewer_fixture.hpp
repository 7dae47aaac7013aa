#pragma once
// Fixtures for the viewer's GL tests: a world file, a store with posed photos, a private Xvfb.
#include "ave/base/geo/world_frame.hpp"
#include "ave/app/render/image.hpp"
#include "ingest/store/store.hpp"
#include "ave/world/files/world_cache.hpp"
#include "test_support.hpp"
#include "viewer_test_world.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace ave::app::viewer::test {

// With AVE_VIEWER_TEST_OUT set, the images a test looked at are copied there for people to see.
inline void keep_for_inspection(const std::filesystem::path& image, const std::string& name) {
  const char* dir = std::getenv("AVE_VIEWER_TEST_OUT");
  if (dir == nullptr || *dir == '\0') return;
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(image, std::filesystem::path(dir) / name, std::filesystem::copy_options::overwrite_existing);
}

// A checkerboard photo (orange and blue, 16 px squares) so a projection is easy to recognise.
inline app::render::Rgba8Image checkerboard(int w, int h) {
  app::render::Rgba8Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = img.pixel(x, y);
      const bool a = ((x / 16) + (y / 16)) % 2 == 0;
      p[0] = a ? 250 : 20;
      p[1] = a ? 140 : 60;
      p[2] = a ? 20 : 230;
      p[3] = 255;
    }
  return img;
}

struct TestFrame {
  std::int64_t frame_id = 0;
  Eigen::Vector2d position_W_m;  // camera on the ground plane, 1.7 m up
  double heading_true_deg = 0;
};

// One photo session in a new store: each photo has an EXIF-like geo pose with a compass heading
// and no tilt (a partial pose). Returns the frames' ids in the order given.
inline std::vector<std::int64_t> make_store(const std::filesystem::path& db, const std::filesystem::path& scratch,
                                            const world::model::WorldModel& world,
                                            const std::vector<std::pair<Eigen::Vector2d, double>>& cameras) {
  const app::render::Rgba8Image photo = checkerboard(320, 240);
  ingest::store::Store s = ingest::store::Store::open(db);
  const base::geo::WorldFrame frame(base::geo::Geodetic{world.anchor.lat_deg, world.anchor.lon_deg},
                              base::geo::UtmZone{world.anchor.utm_zone, world.anchor.northern_hemisphere});
  std::vector<std::int64_t> ids;
  ingest::store::Transaction tx(s);
  ingest::store::SessionRecord session;
  session.kind = ingest::store::SessionKind::photo_ingest;
  session.label = "viewer test";
  session.started_utc_ns = 1'700'000'000'000'000'000;
  const std::int64_t session_id = s.add_session(session);
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    // Each photo differs (a marker row) so the content-addressed store keeps them apart.
    app::render::Rgba8Image img = photo;
    for (int x = 0; x < static_cast<int>(i) + 1; ++x) img.pixel(x, 0)[1] = 255;
    const std::filesystem::path png = scratch / ("photo_" + std::to_string(i) + ".png");
    app::render::write_png(png, img);
    std::ifstream in(png, std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const ingest::store::StoredImage stored = s.put_image(bytes, "png");
    ingest::store::FrameRecord f;
    f.session_id = session_id;
    f.source = ingest::store::FrameSource::photo;
    f.utc_ns = session.started_utc_ns + static_cast<std::int64_t>(i) * 10'000'000'000;
    f.image_sha256 = stored.sha256;
    f.image_ext = "png";
    f.image_bytes = stored.bytes;
    f.source_path = png.string();
    f.width_px = 320;
    f.height_px = 240;
    const auto k = world::camera::CameraIntrinsics::from_hfov(320, 240, 60.0);
    f.intrinsics = ingest::store::FrameIntrinsics{k.fx_px, k.fy_px, k.cx_px, k.cy_px, "test"};
    const std::int64_t id = s.add_frame(f).frame_id;
    ingest::store::GeoPoseRecord g;
    g.frame_id = id;
    g.source = ingest::store::GeoPoseSource::exif;
    const base::geo::Geodetic ll = frame.to_geodetic(cameras[i].first);
    g.lat_deg = ll.lat_deg;
    g.lon_deg = ll.lon_deg;
    g.h_msl_m = 1.7;
    g.heading_deg = cameras[i].second;
    g.heading_true_north = true;
    s.add_geo_pose(g);
    ids.push_back(id);
  }
  tx.commit();
  return ids;
}

// A private X server for one test: Xvfb on a free display number, killed at the end.
class Xvfb {
public:
  // Xvfb chooses a free display number itself and writes it to a pipe once it accepts clients
  // (-displayfd): tests that run in parallel never race for a number, and a test never takes
  // another test's server for its own.
  Xvfb() {
    if (!ave::test::program_available("Xvfb")) {
      reason_ = "Xvfb is not installed (apt-get install xvfb)";
      return;
    }
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) {
      reason_ = "cannot make a pipe for Xvfb's -displayfd";
      return;
    }
    std::vector<std::string> args{"Xvfb", "-displayfd", "3", "-screen", "0", "1280x720x24", "-nolisten", "tcp"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 3);  // dup2 clears close-on-exec on fd 3
    const int rc = posix_spawnp(&pid_, "Xvfb", &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    if (rc != 0) {
      close(fds[0]);
      reason_ = "cannot start Xvfb";
      pid_ = -1;
      return;
    }
    std::string number;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fds[0], POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      char c = 0;
      if (read(fds[0], &c, 1) != 1) break;  // Xvfb exited before it wrote a number
      if (c == '\n') break;
      number.push_back(c);
    }
    close(fds[0]);
    if (number.empty() || number.find_first_not_of("0123456789") != std::string::npos) {
      stop();
      reason_ = "Xvfb did not report a display within 15 s";
      return;
    }
    display_ = ":" + number;
  }
  ~Xvfb() { stop(); }
  Xvfb(const Xvfb&) = delete;
  Xvfb& operator=(const Xvfb&) = delete;

  const std::optional<std::string>& display() const { return display_; }
  const std::string& reason() const { return reason_; }

private:
  void stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  pid_t pid_ = -1;
  std::optional<std::string> display_;
  std::string reason_;
};

// Sets (or, with nullopt, unsets) an environment variable for one scope.
class ScopedEnv {
public:
  ScopedEnv(std::string name, const std::optional<std::string>& value) : name_(std::move(name)) {
    if (const char* old = std::getenv(name_.c_str())) old_ = old;
    if (value) setenv(name_.c_str(), value->c_str(), 1);
    else unsetenv(name_.c_str());
  }
  ~ScopedEnv() {
    if (old_) setenv(name_.c_str(), old_->c_str(), 1);
    else unsetenv(name_.c_str());
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

private:
  std::string name_;
  std::optional<std::string> old_;
};

// Fraction of pixels that are not the renderer's default sky colour (0.62, 0.74, 0.86).
inline double non_sky_fraction(const app::render::Rgba8Image& img) {
  std::size_t n = 0;
  for (int y = 0; y < img.height_px; ++y)
    for (int x = 0; x < img.width_px; ++x) {
      const std::uint8_t* p = img.pixel(x, y);
      const bool sky = std::abs(p[0] - 158) <= 6 && std::abs(p[1] - 189) <= 6 && std::abs(p[2] - 219) <= 6;
      n += sky ? 0 : 1;
    }
  return static_cast<double>(n) / (static_cast<double>(img.width_px) * img.height_px);
}

// Pixels of the test photos' checkerboard (red and blue squares) in a rendered image: how the
// viewer tests see whether a projected photo is on screen.
inline std::size_t checker_pixels(const ave::app::render::Rgba8Image& img) {
  std::size_t n = 0;
  for (int y = 0; y < img.height_px; ++y)
    for (int x = 0; x < img.width_px; ++x) {
      const std::uint8_t* p = img.pixel(x, y);
      n += ((p[0] > 170 && p[2] < 90) || (p[2] > 150 && p[0] < 80)) ? 1 : 0;
    }
  return n;
}

} // namespace ave::app::viewer::test
