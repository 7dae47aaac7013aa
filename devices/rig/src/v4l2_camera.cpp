#include "devices/rig/v4l2_camera.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace ave::devices::rig {
namespace {

constexpr std::uint32_t capture_type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
constexpr int max_formats_enumerated = 64;   // a driver looping on ENUM_FMT cannot hang us
constexpr int max_consecutive_dq_errors = 100;
constexpr std::size_t max_buffer_length = base::core::max_frame_bytes * 4;  // a raw 16k x 16k frame is rejected earlier

std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

// A fixed-size, maybe unterminated, byte field from a kernel struct as text.
template <std::size_t N> std::string field_text(const __u8 (&field)[N]) {
  const auto* p = reinterpret_cast<const char*>(field);
  return std::string(p, strnlen(p, N));
}

std::uint32_t effective_caps(const v4l2_capability& cap) {
  return (cap.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? cap.device_caps : cap.capabilities;
}

std::vector<std::uint32_t> enum_capture_formats(V4l2Io& io) {
  std::vector<std::uint32_t> out;
  for (int i = 0; i < max_formats_enumerated; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = static_cast<std::uint32_t>(i);
    desc.type = capture_type;
    if (io.enum_format(desc) != 0) break;
    out.push_back(desc.pixelformat);
  }
  return out;
}

std::string join_fourccs(const std::vector<std::uint32_t>& fourccs) {
  std::string s;
  for (const auto f : fourccs) {
    if (!s.empty()) s += ", ";
    s += fourcc_to_string(f);
  }
  return s.empty() ? "none" : s;
}

double fps_of(const v4l2_fract& tpf) {
  return tpf.numerator > 0 && tpf.denominator > 0 ? static_cast<double>(tpf.denominator) / tpf.numerator : 0.0;
}

} // namespace

V4l2Camera::V4l2Camera(V4l2CameraConfig config) : V4l2Camera(std::move(config), make_linux_v4l2_io()) {}

V4l2Camera::V4l2Camera(V4l2CameraConfig config, std::unique_ptr<V4l2Io> io)
    : config_(std::move(config)), io_(std::move(io)) {
  if (!io_) throw std::invalid_argument("V4l2Camera: io is null");
  if (config_.path.empty()) throw std::invalid_argument("V4l2Camera: empty device path");
  if (config_.width_px <= 0 || config_.height_px <= 0 || config_.width_px > base::core::max_frame_dimension_px ||
      config_.height_px > base::core::max_frame_dimension_px) {
    throw std::invalid_argument(
        fmt::format("V4l2Camera {}: size {}x{} outside 1..{}", config_.path, config_.width_px, config_.height_px,
                    base::core::max_frame_dimension_px));
  }
  if (!(config_.fps >= 0.0 && config_.fps <= 1000.0)) {
    throw std::invalid_argument(fmt::format("V4l2Camera {}: fps {} outside 0..1000", config_.path, config_.fps));
  }
  if (config_.buffer_count < 2 || config_.buffer_count > 32) {
    throw std::invalid_argument(fmt::format("V4l2Camera {}: buffer_count {} outside 2..32", config_.path,
                                            config_.buffer_count));
  }
  if (config_.poll_timeout_ms < 1 || config_.poll_timeout_ms > 60000 || config_.max_consecutive_timeouts < 0) {
    throw std::invalid_argument(fmt::format("V4l2Camera {}: poll timeout {} ms outside 1..60000 or negative "
                                            "timeout limit", config_.path, config_.poll_timeout_ms));
  }
  if (!config_.encoder) config_.encoder = make_jpeg_encoder(90);
  try {
    open_and_check();
    negotiate_format();
    negotiate_rate();
    map_buffers();
  } catch (...) {
    unmap_buffers();
    io_->close();
    throw;
  }
}

V4l2Camera::~V4l2Camera() {
  stop();
  unmap_buffers();
  io_->close();
}

void V4l2Camera::open_and_check() {
  const std::string& path = config_.path;
  if (const int err = io_->open(path); err != 0) {
    throw base::core::InputError(path, fmt::format("cannot open the video device: {}", errno_text(err)));
  }
  if (const int err = io_->query_capability(cap_); err != 0) {
    throw base::core::InputError(path, fmt::format("not a V4L2 device (VIDIOC_QUERYCAP failed: {})", errno_text(err)));
  }
  const std::uint32_t caps = effective_caps(cap_);
  const std::string card = field_text(cap_.card);
  const std::string bus = field_text(cap_.bus_info);
  if ((caps & V4L2_CAP_VIDEO_CAPTURE) == 0) {
    throw base::core::InputError(path, fmt::format("V4L2 device '{}' ({}) has no video capture (a metadata or output node?)",
                                       card, bus));
  }
  if ((caps & V4L2_CAP_STREAMING) == 0) {
    throw base::core::InputError(path, fmt::format("V4L2 device '{}' ({}) does not support streaming I/O", card, bus));
  }
  device_id_ = bounded_device_id(bus.empty() ? fmt::format("{} @ {}", card, path) : fmt::format("{} @ {}", card, bus));
}

void V4l2Camera::negotiate_format() {
  const std::string& path = config_.path;
  const std::vector<std::uint32_t> offered = enum_capture_formats(*io_);
  auto offers = [&](std::uint32_t f) { return std::find(offered.begin(), offered.end(), f) != offered.end(); };
  std::uint32_t chosen = 0;
  const bool want_mjpeg = config_.format != V4l2FormatPreference::yuyv;
  const bool want_yuyv = config_.format != V4l2FormatPreference::mjpeg;
  if (want_mjpeg && offers(fourcc_mjpeg)) {
    chosen = fourcc_mjpeg;
  } else if (want_mjpeg && offers(fourcc_jpeg)) {
    chosen = fourcc_jpeg;
  } else if (want_yuyv && offers(fourcc_yuyv)) {
    chosen = fourcc_yuyv;
  } else {
    const char* wanted = config_.format == V4l2FormatPreference::mjpeg  ? "MJPEG"
                         : config_.format == V4l2FormatPreference::yuyv ? "YUYV"
                                                                        : "MJPEG or YUYV";
    throw base::core::InputError(path, fmt::format("'{}' offers {} for capture, not {}", field_text(cap_.card),
                                       join_fourccs(offered), wanted));
  }
  v4l2_format fmt{};
  fmt.type = capture_type;
  fmt.fmt.pix.width = static_cast<std::uint32_t>(config_.width_px);
  fmt.fmt.pix.height = static_cast<std::uint32_t>(config_.height_px);
  fmt.fmt.pix.pixelformat = chosen;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (const int err = io_->set_format(fmt); err != 0) {
    throw base::core::InputError(path, fmt::format("VIDIOC_S_FMT {} {}x{} failed: {}", fourcc_to_string(chosen), config_.width_px,
                                       config_.height_px, errno_text(err)));
  }
  const auto& pix = fmt.fmt.pix;
  if (pix.pixelformat != chosen) {
    throw base::core::InputError(path, fmt::format("asked for {}, the driver set {}", fourcc_to_string(chosen),
                                       fourcc_to_string(pix.pixelformat)));
  }
  if (pix.width == 0 || pix.height == 0 || pix.width > static_cast<std::uint32_t>(base::core::max_frame_dimension_px) ||
      pix.height > static_cast<std::uint32_t>(base::core::max_frame_dimension_px)) {
    throw base::core::InputError(path, fmt::format("the driver set an invalid size {}x{}", pix.width, pix.height));
  }
  negotiated_.fourcc = chosen;
  negotiated_.width_px = static_cast<int>(pix.width);
  negotiated_.height_px = static_cast<int>(pix.height);
  negotiated_.bytes_per_line = pix.bytesperline;
  negotiated_.size_image = pix.sizeimage;
  if (chosen == fourcc_yuyv) {
    if (negotiated_.bytes_per_line == 0) negotiated_.bytes_per_line = pix.width * 2;
    if (raw_image_bytes(RawPixelFormat::yuyv, negotiated_.width_px, negotiated_.height_px,
                        negotiated_.bytes_per_line) == 0) {
      throw base::core::InputError(path, fmt::format("the driver set YUYV {}x{} with {} bytes per line", pix.width, pix.height,
                                         pix.bytesperline));
    }
  }
  if (negotiated_.width_px != config_.width_px || negotiated_.height_px != config_.height_px) {
    spdlog::warn("{}: asked for {}x{}, the driver gives {}x{}", path, config_.width_px, config_.height_px,
                 negotiated_.width_px, negotiated_.height_px);
  }
  spdlog::info("{}: {} {}x{}{}", path, fourcc_to_string(chosen), negotiated_.width_px, negotiated_.height_px,
               offers(fourcc_mjpeg) || chosen != fourcc_yuyv ? "" : " (no MJPEG offered: encoding JPEG on the host)");
}

void V4l2Camera::negotiate_rate() {
  const std::string& path = config_.path;
  v4l2_streamparm parm{};
  parm.type = capture_type;
  const int gerr = io_->get_parm(parm);
  negotiated_.fps_settable = gerr == 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) != 0;
  if (gerr == 0) negotiated_.fps = fps_of(parm.parm.capture.timeperframe);
  if (config_.fps <= 0.0) return;
  if (!negotiated_.fps_settable) {
    spdlog::warn("{}: the driver cannot set the frame rate (asked {:.3g} fps; it runs at {})", path, config_.fps,
                 negotiated_.fps > 0 ? fmt::format("{:.3g} fps", negotiated_.fps) : std::string("an unstated rate"));
    return;
  }
  // timeperframe as a reduced fraction of milliseconds-per-1000-frames: exact for integer and
  // NTSC-style rates (29.97 -> 1000/29970).
  const auto den = static_cast<std::uint32_t>(std::lround(config_.fps * 1000.0));
  std::uint32_t num = 1000;
  const std::uint32_t g = std::gcd(num, den);
  v4l2_streamparm want{};
  want.type = capture_type;
  want.parm.capture.timeperframe.numerator = num / g;
  want.parm.capture.timeperframe.denominator = den / g;
  if (const int err = io_->set_parm(want); err != 0) {
    spdlog::warn("{}: the driver refused {:.3g} fps ({}); keeping {:.3g} fps", path, config_.fps, errno_text(err),
                 negotiated_.fps);
    return;
  }
  v4l2_streamparm now{};
  now.type = capture_type;
  const double got = io_->get_parm(now) == 0 ? fps_of(now.parm.capture.timeperframe)
                                             : fps_of(want.parm.capture.timeperframe);
  negotiated_.fps = got;
  if (std::abs(got - config_.fps) > 0.01) {
    spdlog::warn("{}: asked for {:.3g} fps, the driver gives {:.3g} fps", path, config_.fps, got);
  }
}

void V4l2Camera::map_buffers() {
  const std::string& path = config_.path;
  v4l2_requestbuffers req{};
  req.count = static_cast<std::uint32_t>(config_.buffer_count);
  req.type = capture_type;
  req.memory = V4L2_MEMORY_MMAP;
  if (const int err = io_->request_buffers(req); err != 0) {
    throw base::core::InputError(path, fmt::format("VIDIOC_REQBUFS ({} mmap buffers) failed: {}", config_.buffer_count,
                                       errno_text(err)));
  }
  if (req.count < 2 || req.count > 32) {
    throw base::core::InputError(path, fmt::format("the driver gives {} buffers (2..32 needed)", req.count));
  }
  mappings_.reserve(req.count);
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.index = i;
    buf.type = capture_type;
    buf.memory = V4L2_MEMORY_MMAP;
    if (const int err = io_->query_buffer(buf); err != 0) {
      throw base::core::InputError(path, fmt::format("VIDIOC_QUERYBUF {} failed: {}", i, errno_text(err)));
    }
    if (buf.length == 0 || buf.length > max_buffer_length) {
      throw base::core::InputError(path, fmt::format("buffer {} has length {} (1..{} accepted)", i, buf.length, max_buffer_length));
    }
    void* addr = nullptr;
    if (const int err = io_->map(buf.length, buf.m.offset, &addr); err != 0) {
      throw base::core::InputError(path, fmt::format("mmap of buffer {} ({} bytes) failed: {}", i, buf.length, errno_text(err)));
    }
    mappings_.push_back({addr, buf.length});
  }
  negotiated_.buffer_count = static_cast<int>(req.count);
}

void V4l2Camera::unmap_buffers() {
  for (auto& m : mappings_) io_->unmap(m.addr, m.length);
  if (!mappings_.empty()) {
    v4l2_requestbuffers req{};
    req.count = 0;
    req.type = capture_type;
    req.memory = V4L2_MEMORY_MMAP;
    io_->request_buffers(req);  // frees the driver's buffers; failure (device gone) changes nothing
  }
  mappings_.clear();
}

template <typename F> void V4l2Camera::bump(F&& f) {
  std::lock_guard lock(stats_mutex_);
  f(stats_);
}

V4l2Stats V4l2Camera::stats() const {
  std::lock_guard lock(stats_mutex_);
  return stats_;
}

void V4l2Camera::start(MessageSink sink) {
  if (thread_.joinable()) throw std::logic_error(fmt::format("V4l2Camera {}: already started", config_.path));
  thread_ = std::jthread([this, s = std::move(sink)](std::stop_token st) {
    try {
      run(st, s);
    } catch (const std::exception& e) {  // a throwing sink or encoder must not terminate the daemon
      spdlog::error("{}: capture thread ended: {}", config_.path, e.what());
      io_->stream_off(V4L2_BUF_TYPE_VIDEO_CAPTURE);
      reason_ = V4l2StopReason::io_error;
    }
  });
}

void V4l2Camera::stop() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
}

V4l2StopReason V4l2Camera::run(std::stop_token stop, const MessageSink& sink) {
  const std::string& path = config_.path;
  reason_ = V4l2StopReason::running;
  auto finish = [&](V4l2StopReason r) {
    if (r != V4l2StopReason::device_gone) io_->stream_off(capture_type);
    reason_ = r;
    return r;
  };
  for (std::uint32_t i = 0; i < mappings_.size(); ++i) {
    v4l2_buffer buf{};
    buf.index = i;
    buf.type = capture_type;
    buf.memory = V4L2_MEMORY_MMAP;
    if (const int err = io_->queue_buffer(buf); err != 0) {
      spdlog::error("{}: VIDIOC_QBUF {} failed: {}", path, i, errno_text(err));
      return finish(err == ENODEV ? V4l2StopReason::device_gone : V4l2StopReason::io_error);
    }
  }
  if (const int err = io_->stream_on(capture_type); err != 0) {
    spdlog::error("{}: VIDIOC_STREAMON failed: {}", path, errno_text(err));
    return finish(err == ENODEV ? V4l2StopReason::device_gone : V4l2StopReason::io_error);
  }
  {
    base::core::DeviceHello hello;
    hello.t.host_ns = hello.t.device_ns = host_monotonic_ns();
    hello.kind = "camera";
    hello.make = field_text(cap_.driver);
    hello.model = field_text(cap_.card);
    hello.serial = field_text(cap_.bus_info);
    hello.platform = "rig";
    sink(base::core::DeviceMessage{device_id_, std::move(hello)});
  }
  last_sequence_.reset();
  int timeouts = 0;
  int dq_errors = 0;
  while (!stop.stop_requested()) {
    const int perr = io_->poll(config_.poll_timeout_ms);
    if (perr == ETIMEDOUT) {
      bump([](V4l2Stats& s) { ++s.poll_timeouts; });
      ++timeouts;
      spdlog::debug("{}: no frame within {} ms", path, config_.poll_timeout_ms);
      if (config_.max_consecutive_timeouts > 0 && timeouts >= config_.max_consecutive_timeouts) {
        spdlog::error("{}: no frame in {} consecutive waits of {} ms; giving up", path, timeouts,
                      config_.poll_timeout_ms);
        return finish(V4l2StopReason::too_many_timeouts);
      }
      continue;
    }
    if (perr == ENODEV) {
      spdlog::error("{}: the device disappeared ({})", path, device_id_);
      return finish(V4l2StopReason::device_gone);
    }
    if (perr != 0) {
      spdlog::error("{}: poll failed: {}", path, errno_text(perr));
      return finish(V4l2StopReason::io_error);
    }
    timeouts = 0;
    v4l2_buffer buf{};
    buf.type = capture_type;
    buf.memory = V4L2_MEMORY_MMAP;
    const int derr = io_->dequeue_buffer(buf);
    if (derr == EAGAIN) continue;
    if (derr == ENODEV) {
      spdlog::error("{}: the device disappeared ({})", path, device_id_);
      return finish(V4l2StopReason::device_gone);
    }
    if (derr == EIO) {
      // The V4L2 spec: a transient error (signal loss); the buffer may come back flagged ERROR.
      bump([](V4l2Stats& s) { ++s.frames_errored; });
      if (++dq_errors >= max_consecutive_dq_errors) {
        spdlog::error("{}: {} consecutive VIDIOC_DQBUF errors; giving up", path, dq_errors);
        return finish(V4l2StopReason::io_error);
      }
      continue;
    }
    if (derr != 0) {
      spdlog::error("{}: VIDIOC_DQBUF failed: {}", path, errno_text(derr));
      return finish(V4l2StopReason::io_error);
    }
    dq_errors = 0;
    if (buf.index >= mappings_.size()) {
      bump([](V4l2Stats& s) { ++s.bad_buffer_index; });
      spdlog::warn("{}: the driver returned buffer index {} of {}; skipped", path, buf.index, mappings_.size());
      continue;  // not ours: nothing to requeue
    }
    handle_buffer(buf, sink);
    if (stop.stop_requested()) break;
  }
  return finish(V4l2StopReason::stopped);
}

void V4l2Camera::handle_buffer(const v4l2_buffer& buf, const MessageSink& sink) {
  const std::string& path = config_.path;
  const std::int64_t dequeued_ns = host_monotonic_ns();
  const Mapping& m = mappings_[buf.index];

  // Sequence gaps: the driver numbers every frame it captured, so a jump is frames it dropped.
  if (last_sequence_ && buf.sequence > *last_sequence_ + 1) {
    const std::uint64_t gap = buf.sequence - *last_sequence_ - 1;
    bump([gap](V4l2Stats& s) { s.frames_dropped += gap; });
    spdlog::debug("{}: {} frame(s) dropped before sequence {}", path, gap, buf.sequence);
  }
  if (!last_sequence_ || buf.sequence > *last_sequence_) last_sequence_ = buf.sequence;

  // Copy what we need, then give the buffer straight back to the driver.
  bool ok = true;
  std::vector<std::uint8_t> bytes;
  const bool is_jpeg = negotiated_.fourcc != fourcc_yuyv;
  if ((buf.flags & V4L2_BUF_FLAG_ERROR) != 0) {
    bump([](V4l2Stats& s) { ++s.frames_errored; });
    spdlog::debug("{}: buffer {} flagged ERROR; skipped", path, buf.index);
    ok = false;
  } else if (buf.bytesused == 0 || buf.bytesused > m.length ||
             (is_jpeg && buf.bytesused > base::core::max_frame_bytes) ||
             (!is_jpeg && buf.bytesused < static_cast<std::size_t>(negotiated_.bytes_per_line) *
                                             static_cast<std::size_t>(negotiated_.height_px))) {
    bump([](V4l2Stats& s) { ++s.frames_truncated; });
    spdlog::debug("{}: buffer {} holds {} of {} bytes; skipped", path, buf.index, buf.bytesused, m.length);
    ok = false;
  } else {
    const auto* p = static_cast<const std::uint8_t*>(m.addr);
    bytes.assign(p, p + buf.bytesused);
    if (is_jpeg && !jpeg_is_complete(bytes)) {
      bump([](V4l2Stats& s) { ++s.frames_truncated; });
      spdlog::debug("{}: MJPEG frame {} has no SOI/EOI (truncated); skipped", path, buf.sequence);
      ok = false;
    }
  }
  v4l2_buffer again{};
  again.index = buf.index;
  again.type = capture_type;
  again.memory = V4L2_MEMORY_MMAP;
  if (const int err = io_->queue_buffer(again); err != 0) {
    // The next poll/DQBUF reports ENODEV if the device went; anything else costs one buffer.
    spdlog::warn("{}: requeue of buffer {} failed: {}", path, buf.index, errno_text(err));
  }
  if (!ok) return;

  base::core::CameraFrame frame;
  frame.timing.frame_id = buf.sequence;
  if ((buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC &&
      (buf.timestamp.tv_sec > 0 || buf.timestamp.tv_usec > 0)) {
    const std::int64_t t = static_cast<std::int64_t>(buf.timestamp.tv_sec) * 1'000'000'000 +
                           static_cast<std::int64_t>(buf.timestamp.tv_usec) * 1'000;
    frame.timing.exposure_start = base::core::SampleTime{t, t};
  } else {
    bump([](V4l2Stats& s) { ++s.timestamps_replaced; });
    if (!warned_timestamp_) {
      spdlog::warn("{}: buffers carry no monotonic timestamp (flags {:#x}); using the dequeue time", path, buf.flags);
      warned_timestamp_ = true;
    }
    frame.timing.exposure_start = base::core::SampleTime{dequeued_ns, dequeued_ns};
  }
  frame.width_px = negotiated_.width_px;
  frame.height_px = negotiated_.height_px;
  if (is_jpeg) {
    frame.data = std::move(bytes);
  } else {
    RawImage raw;
    raw.format = RawPixelFormat::yuyv;
    raw.width_px = negotiated_.width_px;
    raw.height_px = negotiated_.height_px;
    raw.stride_bytes = negotiated_.bytes_per_line;
    raw.data = bytes;
    try {
      frame.data = config_.encoder(raw);
    } catch (const std::exception& e) {
      bump([](V4l2Stats& s) { ++s.encode_failures; });
      spdlog::warn("{}: frame {} could not be encoded: {}", path, buf.sequence, e.what());
      return;
    }
    if (frame.data.empty() || frame.data.size() > base::core::max_frame_bytes) {
      bump([](V4l2Stats& s) { ++s.encode_failures; });
      spdlog::warn("{}: frame {} encoded to {} bytes; skipped", path, buf.sequence, frame.data.size());
      return;
    }
  }
  bump([](V4l2Stats& s) { ++s.frames_delivered; });
  sink(base::core::DeviceMessage{device_id_, std::move(frame)});
}

std::vector<V4l2DeviceInfo> list_v4l2_devices() {
  std::vector<V4l2DeviceInfo> out;
  std::error_code ec;
  std::vector<std::string> paths;
  for (const auto& entry : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("video", 0) == 0) paths.push_back(entry.path().string());
  }
  std::sort(paths.begin(), paths.end());
  for (const auto& path : paths) {
    auto io = make_linux_v4l2_io();
    if (const int err = io->open(path); err != 0) {
      spdlog::debug("{}: cannot open: {}", path, errno_text(err));
      continue;
    }
    v4l2_capability cap{};
    if (const int err = io->query_capability(cap); err != 0) {
      spdlog::debug("{}: not a V4L2 device: {}", path, errno_text(err));
      continue;
    }
    const std::uint32_t caps = effective_caps(cap);
    if ((caps & V4L2_CAP_VIDEO_CAPTURE) == 0 || (caps & V4L2_CAP_STREAMING) == 0) {
      spdlog::debug("{}: no streaming video capture", path);
      continue;
    }
    V4l2DeviceInfo info;
    info.path = path;
    info.driver = field_text(cap.driver);
    info.card = field_text(cap.card);
    info.bus_info = field_text(cap.bus_info);
    for (const auto f : enum_capture_formats(*io)) info.formats.push_back(fourcc_to_string(f));
    out.push_back(std::move(info));
  }
  return out;
}

} // namespace ave::devices::rig
