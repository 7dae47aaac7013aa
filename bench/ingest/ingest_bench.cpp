// N simulated phones, each streaming what a phone streams — 30 fps JPEG frames (640x480), 400 Hz
// gyroscope and accelerometer, 10 Hz GNSS — over TCP in real time into the real pipeline: the
// framing decoder, per-device bounded queues, one PoseEstimator per phone, the SQLite store (every
// frame's image file fsynced, one transaction per batch) and the MCAP recorder (zstd). A phone
// count is sustained when every IMU sample sent was processed (zero loss), every sender kept its
// schedule (never more than 250 ms behind: backpressure would show here first) and the pipeline
// drained within a second of the end. The largest sustained N is the figure.
// Then: replay speed, a recorded log replayed --fast, as a multiple of real time.
#include "devices/framing/framing_protocol.hpp"
#include "devices/framing/tcp_device_client.hpp"
#include "devices/framing/tcp_device_server.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ingest/synthetic/synthetic_phone.hpp"
#include "ingest/pipeline/live_pipeline.hpp"
#include "ingest/pipeline/recording_sink.hpp"
#include "ingest/pipeline/replay.hpp"
#include "phone_stream.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <thread>

namespace fs = std::filesystem;
using namespace ave;
using Clock = std::chrono::steady_clock;

namespace {

std::int64_t mono_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

struct PhoneResult {
  std::uint64_t imu_sent = 0, frames_sent = 0, gnss_sent = 0;
  double max_lag_s = 0;
};

// One phone: 20 ms ticks; each tick an IMU batch of 8 gyro + 8 accel samples; a frame every
// 1/30 s; a fix every 100 ms. A static phone (the filters run in full whatever the motion).
PhoneResult run_phone(std::uint16_t port, int index, double seconds, const std::vector<std::vector<std::uint8_t>>& jpegs) {
  PhoneResult r;
  devices::framing::TcpDeviceClient c("127.0.0.1", port);
  devices::framing::Hello hello;
  hello.serial = fmt::format("bench-phone-{}", index);
  hello.make = "AVE";
  hello.model = "bench phone";
  c.send(hello);
  bench::PhoneStream phone(index, 30.0, jpegs, 640, 480);
  const auto start = Clock::now();
  for (std::int64_t tick = 0;; ++tick) {
    const auto due = start + std::chrono::milliseconds(20 * tick);
    if (0.02 * static_cast<double>(tick) >= seconds) break;
    std::this_thread::sleep_until(due);
    r.max_lag_s = std::max(r.max_lag_s, std::chrono::duration<double>(Clock::now() - due).count());
    phone.send_tick(c, tick);
  }
  r.imu_sent = phone.counts().imu;
  r.frames_sent = phone.counts().frames;
  r.gnss_sent = phone.counts().gnss;
  c.shutdown_send();
  for (int i = 0; i < 100 && !c.host_closed(); ++i) c.receive(std::chrono::milliseconds(20));
  return r;
}

struct Trial {
  int phones = 0;
  bool sustained = false;
  std::uint64_t imu_sent = 0, imu_processed = 0, frames_sent = 0, frames_stored = 0;
  double max_lag_s = 0, drain_s = 0;
  std::uint64_t producer_waits = 0;
};

Trial run_trial(int phones, double seconds, const fs::path& dir, const std::vector<std::vector<std::uint8_t>>& jpegs) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto store = ingest::store::Store::open(dir / "bench.db");
  ingest::pipeline::SessionDescription session;
  session.world.name = "bench";
  session.world.anchor_lat_deg = 43.7384;
  session.world.anchor_lon_deg = 7.4246;
  session.world.utm_zone = 32;
  session.clock_anchor = {1'780'000'000'000'000'000, mono_ns()};
  ingest::pipeline::PipelineOptions po;
  po.world = ingest::pipeline::ensure_world(store, session.world, "bench");
  po.clock_anchor = session.clock_anchor;
  ingest::pipeline::PipelineCore core(po, store, std::make_shared<const base::geo::Egm96Geoid>());
  ingest::recording::DeviceLogOptions lo;
  lo.mcap.max_chunk_duration_ns = 1'000'000'000;
  ingest::pipeline::LogRecorder recorder(dir / "bench.mcap", session, lo);
  core.set_recorder(&recorder);
  ingest::pipeline::LivePipeline live(core, {});
  ingest::pipeline::DeliverFn deliver = [&live](base::core::DeviceMessage&& m) { return live.deliver(std::move(m)); };
  live.start();
  devices::framing::TcpDeviceServerOptions so;
  so.max_connections = static_cast<std::size_t>(phones) + 4;
  devices::framing::TcpDeviceServer server(so, [&](base::core::DeviceMessage&& m) { deliver(std::move(m)); });

  std::vector<PhoneResult> results(static_cast<std::size_t>(phones));
  std::vector<std::thread> threads;
  for (int i = 0; i < phones; ++i)
    threads.emplace_back([&, i] { results[static_cast<std::size_t>(i)] = run_phone(server.port(), i, seconds, jpegs); });
  for (auto& t : threads) t.join();
  Trial trial;
  trial.phones = phones;
  for (const auto& r : results) {
    trial.imu_sent += r.imu_sent;
    trial.frames_sent += r.frames_sent;
    trial.max_lag_s = std::max(trial.max_lag_s, r.max_lag_s);
  }
  // Drain: wait until the pipeline has processed everything the phones sent.
  const auto end_send = Clock::now();
  auto processed_imu = [&] {
    std::uint64_t n = 0;
    for (const auto& q : live.counters().queues) n += q.second.popped;
    return n;
  };
  const std::uint64_t expected_messages = trial.imu_sent + trial.frames_sent + static_cast<std::uint64_t>(phones) * (1 + static_cast<std::uint64_t>(seconds * 10) + 1);
  while (processed_imu() + static_cast<std::uint64_t>(phones) * 2 < expected_messages &&
         Clock::now() - end_send < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  trial.drain_s = std::chrono::duration<double>(Clock::now() - end_send).count();
  server.stop();
  live.stop();
  recorder.close();
  for (const auto& [id, c] : core.counters().devices) {
    trial.imu_processed += c.gyro + c.accel;
    trial.frames_stored += c.frames_stored;
  }
  for (const auto& [id, q] : live.counters().queues) trial.producer_waits += q.producer_waits;
  trial.sustained = trial.imu_processed == trial.imu_sent && trial.max_lag_s < 0.25 && trial.drain_s < 1.0 &&
                    trial.frames_stored == trial.frames_sent;
  return trial;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_ingest: sustained phones through the real pipeline, and replay speed"};
  double seconds = 10;
  int max_phones = 32;
  double replay_seconds = 60;
  std::string dir = "build/bench-ingest";
  app.add_option("--seconds", seconds, "Seconds per trial")->capture_default_str();
  app.add_option("--max-phones", max_phones, "Stop doubling at this many phones")->capture_default_str();
  app.add_option("--replay-seconds", replay_seconds, "Length of the log replayed for the replay speed")->capture_default_str();
  app.add_option("--dir", dir, "Scratch directory")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  // Distinct real JPEGs (about 30 KB each), so the content-addressed store stores every frame.
  std::vector<std::vector<std::uint8_t>> jpegs;
  const auto k = world::camera::CameraIntrinsics::from_hfov(640, 480, 60);
  for (int i = 0; i < 64; ++i) {
    world::camera::CameraPose p;
    p.p_W_m = Eigen::Vector3d(i * 0.37, i * 1.3, i * 0.11);
    jpegs.push_back(ingest::synthetic::pattern_jpeg(p, k));
  }
  std::printf("phones | IMU sent | IMU processed | frames sent | frames stored | max sender lag s | drain s | producer waits | sustained\n");
  auto report = [&](const Trial& t) {
    std::printf("%6d | %8llu | %13llu | %11llu | %13llu | %16.3f | %7.2f | %14llu | %s\n", t.phones,
                static_cast<unsigned long long>(t.imu_sent), static_cast<unsigned long long>(t.imu_processed),
                static_cast<unsigned long long>(t.frames_sent), static_cast<unsigned long long>(t.frames_stored), t.max_lag_s,
                t.drain_s, static_cast<unsigned long long>(t.producer_waits), t.sustained ? "yes" : "no");
    std::fflush(stdout);
  };
  // Doubling until a count is not sustained, then bisection between the last two.
  int best = 0, failed = 0;
  for (int n = 1; n <= max_phones; n *= 2) {
    const Trial t = run_trial(n, seconds, fs::path(dir) / fmt::format("n{}", n), jpegs);
    report(t);
    if (!t.sustained) {
      failed = n;
      break;
    }
    best = n;
  }
  while (failed > 0 && failed - best > 1) {
    const int n = (best + failed) / 2;
    const Trial t = run_trial(n, seconds, fs::path(dir) / fmt::format("n{}", n), jpegs);
    report(t);
    (t.sustained ? best : failed) = n;
  }
  std::printf("largest sustained N: %d phones (30 fps 640x480 JPEG, 400 Hz gyro+accel, 10 Hz GNSS each)\n", best);

  // Replay speed: the recorded log of a simulated phone (photos every 3 s), replayed --fast.
  ingest::synthetic::SyntheticPhoneOptions o;
  o.duration_s = replay_seconds;
  o.photo_width_px = 640;
  o.photo_height_px = 480;
  const auto log = ingest::synthetic::simulate_phone(o, ingest::synthetic::pattern_jpeg);
  ingest::pipeline::SessionDescription session;
  session.world.name = "bench";
  session.world.anchor_lat_deg = 43.7384;
  session.world.anchor_lon_deg = 7.4246;
  session.world.utm_zone = 32;
  session.clock_anchor = {log.utc_ns_at_host_epoch, log.host_epoch_ns};
  const fs::path replay_dir = fs::path(dir) / "replay";
  fs::remove_all(replay_dir);
  fs::create_directories(replay_dir);
  {
    ingest::pipeline::LogRecorder rec(replay_dir / "phone.mcap", session);
    for (const auto& m : log.messages) rec.record(m);
  }
  auto store = ingest::store::Store::open(replay_dir / "replay.db");
  ingest::pipeline::ReplayOptions ro;
  ro.fast = true;
  const auto r = ingest::pipeline::replay_log(replay_dir / "phone.mcap", store, std::make_shared<const base::geo::Egm96Geoid>(), {}, ro);
  const double span_s = static_cast<double>(r.log_span_ns) / 1e9;
  std::printf("replay --fast: %llu messages, %.1f s of log in %.2f s: %.1fx real time\n", static_cast<unsigned long long>(r.messages),
              span_s, r.wall_s, span_s / r.wall_s);
  return 0;
}
