#pragma once
// What every device backend produces and every consumer of the daemon pipeline takes: one
// message from one device. The backends (devices/) turn a device's own data into these; the
// pipeline (ingest/) queues, fuses, stores, records and publishes them; a replay log (MCAP)
// holds exactly these, so a replay feeds the pipeline what the live run saw.
//
// Times follow CONVENTIONS.md: int64 ns, device clock and host CLOCK_MONOTONIC at arrival
// (SampleTime). Vectors are in the device's body frame B as the device reports it (its platform
// convention is part of the device's configuration).
#include "ave/base/core/sensor_samples.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

namespace ave::base::core {

// Limits every parser of device data checks BEFORE allocating (a device is untrusted input).
inline constexpr std::size_t max_device_id_bytes = 128;
inline constexpr std::size_t max_device_text_bytes = 256;        // make, model, serial, strings
inline constexpr std::size_t max_device_config_bytes = 64 * 1024;  // configuration JSON
// Nesting of a device's configuration JSON (objects and arrays): far above any real
// configuration, far below what breaks a recursive JSON reader (SQLite's json_valid stops at 1000).
inline constexpr std::size_t max_device_config_depth = 32;
// The latest device or host time a message may carry (2^62 ns, 146 years): far beyond any clock,
// and far enough below INT64_MAX that a time plus an exposure or a window never overflows.
inline constexpr std::int64_t max_device_time_ns = std::int64_t{1} << 62;
inline constexpr std::size_t max_frame_bytes = 16 * 1024 * 1024;   // one encoded image
inline constexpr int max_frame_dimension_px = 16384;

// A device announcing itself (once per connection, and again after a reconnect).
struct DeviceHello {
  SampleTime t;
  std::string kind;    // "phone", "rig", "imu", "camera", "gnss"
  std::string make, model, serial;
  std::string platform = "android";  // body-frame convention: "android", "ios", "rig"
  std::string config_json = "{}";    // camera-to-IMU extrinsic, intrinsics, clock model (docs/CONFIG.md)
};

// One encoded camera image (JPEG unless `encoding` says otherwise) with its timing.
// timing.frame_id is the device's own frame sequence number.
struct CameraFrame {
  FrameTiming timing;
  std::string encoding = "jpeg";  // "jpeg" or "png"
  int width_px = 0;
  int height_px = 0;
  // Pinhole intrinsics of the image as sent, pixels; 0 = unknown (the device configuration's apply).
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;
  std::vector<std::uint8_t> data;
};

using DevicePayload = std::variant<DeviceHello, GyroSample, AccelSample, MagSample, GnssFix, CameraFrame>;

struct DeviceMessage {
  std::string device;  // the device's identity: its serial, or its bus path when it has none
  DevicePayload payload;
};

// The host arrival time of any payload.
inline std::int64_t host_time_ns(const DevicePayload& payload) {
  return std::visit(
      [](const auto& p) -> std::int64_t {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, CameraFrame>) {
          return p.timing.exposure_start.host_ns;
        } else {
          return p.t.host_ns;
        }
      },
      payload);
}

} // namespace ave::base::core
