#pragma once
// What a static phone streams, tick by tick, for the ingest benches (bench_ingest, aved_soak):
// every 20 ms a batch of 8 gyroscope + 8 accelerometer samples (400 Hz), camera frames at `fps`
// (real JPEGs, each made unique by a comment segment naming the phone and frame, so the
// content-addressed store keeps every one), and a GNSS fix every 100 ms. Header-only: two small
// bench programs share it.
#include "devices/framing/framing_protocol.hpp"
#include "devices/framing/tcp_device_client.hpp"

#include <cstdint>
#include <random>
#include <vector>

namespace ave::bench {

struct PhoneCounts {
  std::uint64_t imu = 0, frames = 0, gnss = 0;
  std::uint64_t messages() const { return imu + frames + gnss; }  // DeviceMessages they become
};

class PhoneStream {
public:
  // `jpegs`: images of width_px x height_px (held by reference; must outlive the stream).
  PhoneStream(int index, double fps, const std::vector<std::vector<std::uint8_t>>& jpegs, std::uint32_t width_px,
              std::uint32_t height_px)
      : index_(index), fps_(fps), jpegs_(jpegs), width_px_(width_px), height_px_(height_px), rng_(static_cast<unsigned>(index)) {}

  // Sends what is due by tick `tick` (t = 20 ms x tick) on `c`.
  void send_tick(devices::framing::TcpDeviceClient& c, std::int64_t tick) {
    const double t_s = 0.02 * static_cast<double>(tick);
    devices::framing::ImuBatch batch;
    for (int k = 0; k < 8; ++k, ++imu_tick_) {
      const std::int64_t ns = kEpochNs + static_cast<std::int64_t>(imu_tick_) * 2'500'000;
      batch.samples.push_back({devices::framing::ImuSensor::gyro, ns, {noise_(rng_), noise_(rng_), noise_(rng_)}});
      batch.samples.push_back({devices::framing::ImuSensor::accel, ns, {noise_(rng_), 9.80665 + noise_(rng_), noise_(rng_)}});
    }
    c.send(batch);
    counts_.imu += batch.samples.size();
    while (static_cast<double>(counts_.frames) / fps_ <= t_s) send_frame(c);
    while (static_cast<double>(counts_.gnss) / 10.0 <= t_s) send_fix(c);
  }

  const PhoneCounts& counts() const { return counts_; }

private:
  static constexpr std::int64_t kEpochNs = 1'000'000'000;

  void send_frame(devices::framing::TcpDeviceClient& c) {
    const std::uint64_t frame = counts_.frames;
    devices::framing::CameraFrameRecord f;
    f.exposure_start_device_ns = kEpochNs + static_cast<std::int64_t>(static_cast<double>(frame) / fps_ * 1e9);
    f.exposure_ns = 10'000'000;
    f.frame_number = frame;
    f.width_px = width_px_;
    f.height_px = height_px_;
    f.has_intrinsics = true;
    f.fx_px = f.fy_px = 0.9375 * width_px_;
    f.cx_px = 0.5 * width_px_;
    f.cy_px = 0.5 * height_px_;
    const auto& base = jpegs_[(frame + static_cast<std::uint64_t>(index_) * 7919) % jpegs_.size()];
    f.image.assign(base.begin(), base.begin() + 2);
    const std::uint64_t tag = (static_cast<std::uint64_t>(index_) << 40) | frame;
    const std::uint8_t com[4] = {0xFF, 0xFE, 0x00, 0x0A};  // a COM segment of 8 bytes after SOI
    f.image.insert(f.image.end(), com, com + 4);
    for (int b = 0; b < 8; ++b) f.image.push_back(static_cast<std::uint8_t>(tag >> (8 * b)));
    f.image.insert(f.image.end(), base.begin() + 2, base.end());
    c.send(f);
    ++counts_.frames;
  }

  void send_fix(devices::framing::TcpDeviceClient& c) {
    devices::framing::GnssFixRecord g;
    g.device_time_ns = kEpochNs + static_cast<std::int64_t>(static_cast<double>(counts_.gnss) / 10.0 * 1e9);
    g.lat_deg = 43.7384 + 1e-6 * index_;
    g.lon_deg = 7.4246;
    g.h_ellipsoid_m = 60;
    g.horizontal_accuracy_m = 3;
    g.vertical_accuracy_m = 5;
    c.send(g);
    ++counts_.gnss;
  }

  int index_;
  double fps_;
  const std::vector<std::vector<std::uint8_t>>& jpegs_;
  std::uint32_t width_px_, height_px_;
  std::mt19937 rng_;
  std::normal_distribution<double> noise_{0.0, 0.01};
  std::uint64_t imu_tick_ = 0;
  PhoneCounts counts_;
};

} // namespace ave::bench
