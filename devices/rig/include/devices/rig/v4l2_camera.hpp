#pragma once
// A V4L2 capture camera (UVC webcams, capture cards, CSI bridges with a V4L2 video node):
// format negotiation, mmap streaming, and one CameraFrame per dequeued buffer.
//
// Timing: a buffer flagged V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC carries the host CLOCK_MONOTONIC
// time the driver stamped (uvcvideo: first packet of the frame, i.e. about the start of readout),
// so host_ns = device_ns = that time: the device has no other clock. Buffers with any other
// timestamp type (unknown, copy) get the dequeue time instead, counted in
// V4l2Stats::timestamps_replaced and logged once.
#include "devices/rig/rig_common.hpp"
#include "devices/rig/v4l2_io.hpp"

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

namespace ave::devices::rig {

enum class V4l2FormatPreference {
  automatic,  // MJPEG when the device offers it, else YUYV
  mjpeg,      // MJPEG only (error when not offered)
  yuyv,       // YUYV only (error when not offered)
};

struct V4l2CameraConfig {
  std::string path = "/dev/video0";
  int width_px = 1280;                    // requested; the driver's choice is taken and logged
  int height_px = 720;
  double fps = 30.0;                      // requested; 0 = leave the driver's rate
  V4l2FormatPreference format = V4l2FormatPreference::automatic;
  int buffer_count = 4;                   // mmap buffers, 2..32
  int poll_timeout_ms = 1000;             // one wait for a frame, 1..60000
  // Consecutive poll timeouts after which the loop gives up (0 = never; the loop then only ends
  // on stop or a fatal error).
  int max_consecutive_timeouts = 0;
  FrameEncoder encoder;                   // YUYV -> JPEG; empty = make_jpeg_encoder(90)
};

// What the driver agreed to.
struct V4l2Negotiated {
  std::uint32_t fourcc = 0;               // V4L2_PIX_FMT_MJPEG or V4L2_PIX_FMT_YUYV
  int width_px = 0, height_px = 0;
  std::uint32_t bytes_per_line = 0, size_image = 0;
  double fps = 0.0;                       // 0 = the driver does not say
  bool fps_settable = false;              // V4L2_CAP_TIMEPERFRAME
  int buffer_count = 0;
};

// Counters, readable while streaming.
struct V4l2Stats {
  std::uint64_t frames_delivered = 0;
  std::uint64_t frames_dropped = 0;        // sequence gaps reported by the driver
  std::uint64_t frames_truncated = 0;      // bytesused 0, MJPEG without SOI/EOI, short YUYV
  std::uint64_t frames_errored = 0;        // V4L2_BUF_FLAG_ERROR or EIO from DQBUF
  std::uint64_t bad_buffer_index = 0;      // the driver returned an index we never queued
  std::uint64_t encode_failures = 0;
  std::uint64_t timestamps_replaced = 0;   // non-monotonic timestamp -> dequeue time
  std::uint64_t poll_timeouts = 0;
};

// How the capture loop ended.
enum class V4l2StopReason { running, stopped, device_gone, too_many_timeouts, io_error };

class V4l2Camera {
public:
  // Opens the device, checks it captures and streams, negotiates format, size and rate, and maps
  // the buffers. Throws ave::base::core::InputError(config.path, ...) when the path is missing, is not a V4L2
  // capture device (names the path and the failing request), offers neither MJPEG nor YUYV (lists
  // what it offers), or refuses the buffers; std::invalid_argument for an out-of-range config.
  V4l2Camera(V4l2CameraConfig config, std::unique_ptr<V4l2Io> io);
  explicit V4l2Camera(V4l2CameraConfig config);  // with make_linux_v4l2_io()
  ~V4l2Camera();
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  // "<card> @ <bus_info>" from VIDIOC_QUERYCAP, bounded to max_device_id_bytes.
  const std::string& device_id() const { return device_id_; }
  const V4l2Negotiated& negotiated() const { return negotiated_; }
  const v4l2_capability& capability() const { return cap_; }

  // Starts the capture thread: a DeviceHello, then one CameraFrame per good buffer, to `sink`.
  // An exception from the sink ends the thread (logged, V4l2StopReason::io_error); encoder
  // exceptions only cost their frame (V4l2Stats::encode_failures).
  // Throws std::logic_error when already started.
  void start(MessageSink sink);
  // Stops and joins the thread (idempotent; also done by the destructor).
  void stop();

  // The capture loop itself, on the caller's thread: queues the buffers, streams on, delivers
  // until `stop` is requested or a fatal error (ENODEV, repeated timeouts), streams off. Returns
  // why it ended. start() runs this on its own thread.
  V4l2StopReason run(std::stop_token stop, const MessageSink& sink);

  V4l2Stats stats() const;
  V4l2StopReason stop_reason() const { return reason_.load(); }

private:
  struct Mapping {
    void* addr = nullptr;
    std::size_t length = 0;
  };
  void open_and_check();
  void negotiate_format();
  void negotiate_rate();
  void map_buffers();
  void unmap_buffers();
  void handle_buffer(const v4l2_buffer& buf, const MessageSink& sink);
  template <typename F> void bump(F&& f);

  V4l2CameraConfig config_;
  std::unique_ptr<V4l2Io> io_;
  v4l2_capability cap_{};
  std::string device_id_;
  V4l2Negotiated negotiated_;
  std::vector<Mapping> mappings_;
  mutable std::mutex stats_mutex_;
  V4l2Stats stats_;
  std::optional<std::uint32_t> last_sequence_;
  bool warned_timestamp_ = false;
  std::atomic<V4l2StopReason> reason_{V4l2StopReason::running};
  std::jthread thread_;
};

// One V4L2 video node that can capture.
struct V4l2DeviceInfo {
  std::string path;        // /dev/videoN
  std::string driver, card, bus_info;
  std::vector<std::string> formats;  // fourccs offered for capture
};

// Every /dev/video* node that opens and reports V4L2_CAP_VIDEO_CAPTURE + STREAMING (others, and
// nodes that cannot be opened, are logged at debug level and left out). Sorted by path.
std::vector<V4l2DeviceInfo> list_v4l2_devices();

} // namespace ave::devices::rig
