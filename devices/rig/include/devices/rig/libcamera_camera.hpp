#pragma once
// Cameras through libcamera (CSI sensors behind an ISP, and UVC webcams through libcamera's UVC
// pipeline). libcamera's headers stay out of this header.
//
// Timing: each completed request's controls::SensorTimestamp is the start of exposure of the
// frame's first line on CLOCK_MONOTONIC (ns), so host_ns = device_ns = it; a request without it
// falls back to the buffer's timestamp (also CLOCK_MONOTONIC, end of frame), counted in
// LibcameraStats::timestamps_from_buffer. controls::ExposureTime (µs), when reported, gives
// FrameTiming::exposure_ns.
#include "devices/rig/rig_common.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ave::devices::rig {

struct LibcameraCameraInfo {
  std::string id;        // libcamera's stable camera id (the device id AVE uses)
  std::string model;     // properties::Model, "" when absent
  std::string location;  // "front", "back", "external", "" when absent
};

// Owns a started libcamera::CameraManager. libcamera aborts the process when two managers exist,
// so a second LibcameraManager alive at once throws std::logic_error instead.
class LibcameraManager {
public:
  // Throws std::runtime_error when the manager does not start (names libcamera's error).
  LibcameraManager();
  ~LibcameraManager();
  LibcameraManager(const LibcameraManager&) = delete;
  LibcameraManager& operator=(const LibcameraManager&) = delete;

  std::vector<LibcameraCameraInfo> cameras() const;
  static std::string version();  // libcamera's version string

  struct Impl;
  Impl& impl() const { return *impl_; }

private:
  std::unique_ptr<Impl> impl_;
};

enum class LibcameraRole { video_recording, viewfinder };

struct LibcameraCameraConfig {
  std::string camera_id;                 // as listed by LibcameraManager::cameras()
  int width_px = 1280;                   // requested; libcamera's adjustment is taken and logged
  int height_px = 720;
  double fps = 30.0;                     // via controls::FrameDurationLimits; 0 = the camera's rate
  LibcameraRole role = LibcameraRole::video_recording;
  int buffer_count = 4;                  // 2..16
  int queue_depth = 3;                   // frames waiting for the encoder thread, 1..16 (oldest dropped)
  FrameEncoder encoder;                  // YUYV/NV12 -> JPEG; empty = make_jpeg_encoder(90)
};

struct LibcameraStats {
  std::uint64_t frames_delivered = 0;
  std::uint64_t frames_dropped = 0;          // sequence gaps
  std::uint64_t frames_errored = 0;          // FrameError, short or oversized buffers
  std::uint64_t queue_overflows = 0;         // the encoder fell behind: oldest waiting frame dropped
  std::uint64_t encode_failures = 0;
  std::uint64_t timestamps_from_buffer = 0;  // no SensorTimestamp in the request metadata
};

class LibcameraCamera {
public:
  // Acquires and configures the camera: MJPEG when the stream offers it, else YUYV, else NV12.
  // Throws ave::base::core::InputError(config.camera_id, ...) when no such camera exists (lists the ones that
  // do), it is busy, the role or every usable pixel format is refused, or buffers cannot be
  // allocated or mapped; std::invalid_argument for an out-of-range config. `manager` must outlive
  // the camera.
  LibcameraCamera(const LibcameraManager& manager, LibcameraCameraConfig config);
  ~LibcameraCamera();
  LibcameraCamera(const LibcameraCamera&) = delete;
  LibcameraCamera& operator=(const LibcameraCamera&) = delete;

  const std::string& device_id() const;
  std::string pixel_format() const;  // libcamera's name: "MJPEG", "YUYV", "NV12"
  int width_px() const;
  int height_px() const;

  // Starts capture: a DeviceHello (delivered on the caller's thread, before capture starts), then
  // CameraFrames, delivered from this camera's own encoder thread. Throws std::logic_error when started twice, ave::base::core::InputError when libcamera refuses
  // to start or queue requests.
  void start(MessageSink sink);
  // Stops capture (libcamera cancels pending requests), drains, and joins the thread. Idempotent.
  void stop();

  LibcameraStats stats() const;

  struct Impl;

private:
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::devices::rig
