#include "devices/rig/libcamera_camera.hpp"
#include "map_failed.hpp"

#include "ave/base/core/error.hpp"

#include <libcamera/camera.h>
#include <libcamera/camera_manager.h>
#include <libcamera/control_ids.h>
#include <libcamera/formats.h>
#include <libcamera/framebuffer.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/property_ids.h>
#include <libcamera/request.h>
#include <libcamera/stream.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>
#include <utility>

namespace ave::devices::rig {
namespace {

std::atomic<bool>& manager_alive() {
  // libcamera itself allows one CameraManager per process (a second one is a fatal log); this
  // flag turns that into an exception. It mirrors libcamera's own process-wide state.
  static std::atomic<bool> alive{false};
  return alive;
}

std::string location_name(std::optional<std::int32_t> loc) {
  if (!loc) return "";
  switch (*loc) {
    case libcamera::properties::CameraLocationFront: return "front";
    case libcamera::properties::CameraLocationBack: return "back";
    case libcamera::properties::CameraLocationExternal: return "external";
    default: return fmt::format("location {}", *loc);
  }
}

} // namespace

struct LibcameraManager::Impl {
  libcamera::CameraManager manager;
};

LibcameraManager::LibcameraManager() {
  if (manager_alive().exchange(true)) {
    throw std::logic_error("LibcameraManager: libcamera allows one camera manager per process; one is alive");
  }
  try {
    impl_ = std::make_unique<Impl>();
    if (const int err = impl_->manager.start(); err != 0) {
      throw std::runtime_error(fmt::format("libcamera camera manager did not start: {}", std::strerror(-err)));
    }
  } catch (...) {
    impl_.reset();
    manager_alive() = false;
    throw;
  }
  spdlog::debug("libcamera {}: {} camera(s)", version(), impl_->manager.cameras().size());
}

LibcameraManager::~LibcameraManager() {
  impl_->manager.stop();
  impl_.reset();
  manager_alive() = false;
}

std::string LibcameraManager::version() { return libcamera::CameraManager::version(); }

std::vector<LibcameraCameraInfo> LibcameraManager::cameras() const {
  std::vector<LibcameraCameraInfo> out;
  for (const auto& cam : impl_->manager.cameras()) {
    LibcameraCameraInfo info;
    info.id = cam->id();
    info.model = cam->properties().get(libcamera::properties::Model).value_or("");
    info.location = location_name(cam->properties().get(libcamera::properties::Location));
    out.push_back(std::move(info));
  }
  return out;
}

struct LibcameraCamera::Impl {
  struct Mapping {
    void* addr = nullptr;
    std::size_t length = 0;
  };
  struct PlaneView {
    const std::uint8_t* data = nullptr;
    std::size_t length = 0;
  };
  struct Pending {
    std::uint32_t sequence = 0;
    std::int64_t t_ns = 0;
    std::int64_t exposure_ns = 0;
    std::vector<std::uint8_t> bytes;
  };

  LibcameraCameraConfig config;
  std::string id;
  std::shared_ptr<libcamera::Camera> camera;
  bool acquired = false;
  std::unique_ptr<libcamera::CameraConfiguration> cam_config;
  libcamera::Stream* stream = nullptr;
  libcamera::PixelFormat format;
  int width = 0, height = 0;
  std::size_t stride = 0;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator;
  std::vector<Mapping> mappings;
  std::vector<std::vector<PlaneView>> planes;  // per buffer (cookie), per plane
  std::vector<std::unique_ptr<libcamera::Request>> requests;

  std::atomic<bool> running{false};
  mutable std::mutex mutex;  // stats, queue, last_sequence
  std::condition_variable_any cv;
  std::deque<Pending> queue;
  LibcameraStats stats;
  std::optional<std::uint32_t> last_sequence;
  MessageSink sink;
  std::jthread worker;

  bool is_jpeg() const { return format == libcamera::formats::MJPEG; }

  void on_request_complete(libcamera::Request* request);
  void deliver(Pending&& p);
  void release_all();
};

void LibcameraCamera::Impl::on_request_complete(libcamera::Request* request) {
  if (request->status() == libcamera::Request::RequestCancelled || !running) return;
  libcamera::FrameBuffer* buffer = request->findBuffer(stream);
  auto requeue = [&] {
    request->reuse(libcamera::Request::ReuseBuffers);
    if (running && camera->queueRequest(request) != 0) spdlog::warn("{}: requeue failed", id);
  };
  if (buffer == nullptr || buffer->cookie() >= planes.size()) {
    std::lock_guard lock(mutex);
    ++stats.frames_errored;
    return;  // not a buffer we gave: never requeue what we do not own
  }
  const libcamera::FrameMetadata& md = buffer->metadata();
  Pending p;
  p.sequence = md.sequence;
  bool ok = md.status == libcamera::FrameMetadata::FrameSuccess;
  const auto& views = planes[buffer->cookie()];
  const auto md_planes = md.planes();
  if (ok && md_planes.size() != views.size()) ok = false;
  std::size_t total = 0;
  for (std::size_t i = 0; ok && i < views.size(); ++i) {
    if (md_planes[i].bytesused > views[i].length) ok = false;
    total += md_planes[i].bytesused;
  }
  const std::size_t need = is_jpeg() ? 4
                           : raw_image_bytes(format == libcamera::formats::YUYV ? RawPixelFormat::yuyv
                                                                                : RawPixelFormat::nv12,
                                             width, height, stride);
  if (ok && (total < need || total > base::core::max_frame_bytes * 4 || (is_jpeg() && total > base::core::max_frame_bytes))) ok = false;
  if (ok) {
    p.bytes.reserve(total);
    for (std::size_t i = 0; i < views.size(); ++i) {
      p.bytes.insert(p.bytes.end(), views[i].data, views[i].data + md_planes[i].bytesused);
    }
    if (is_jpeg() && !jpeg_is_complete(p.bytes)) ok = false;
  }
  const auto sensor_ts = request->metadata().get(libcamera::controls::SensorTimestamp);
  const auto exposure_us = request->metadata().get(libcamera::controls::ExposureTime);
  p.t_ns = sensor_ts ? *sensor_ts : static_cast<std::int64_t>(md.timestamp);
  if (exposure_us && *exposure_us > 0) p.exposure_ns = static_cast<std::int64_t>(*exposure_us) * 1000;
  requeue();
  std::lock_guard lock(mutex);
  if (last_sequence && p.sequence > *last_sequence + 1) stats.frames_dropped += p.sequence - *last_sequence - 1;
  if (!last_sequence || p.sequence > *last_sequence) last_sequence = p.sequence;
  if (!ok) {
    ++stats.frames_errored;
    return;
  }
  if (!sensor_ts) ++stats.timestamps_from_buffer;
  if (queue.size() >= static_cast<std::size_t>(config.queue_depth)) {
    queue.pop_front();
    ++stats.queue_overflows;
  }
  queue.push_back(std::move(p));
  cv.notify_one();
}

void LibcameraCamera::Impl::deliver(Pending&& p) {
  base::core::CameraFrame frame;
  frame.timing.frame_id = p.sequence;
  frame.timing.exposure_start = base::core::SampleTime{p.t_ns, p.t_ns};
  frame.timing.exposure_ns = p.exposure_ns;
  frame.width_px = width;
  frame.height_px = height;
  if (is_jpeg()) {
    frame.data = std::move(p.bytes);
  } else {
    RawImage raw;
    raw.format = format == libcamera::formats::YUYV ? RawPixelFormat::yuyv : RawPixelFormat::nv12;
    raw.width_px = width;
    raw.height_px = height;
    raw.stride_bytes = stride;
    raw.data = p.bytes;
    try {
      frame.data = config.encoder(raw);
    } catch (const std::exception& e) {
      spdlog::warn("{}: frame {} could not be encoded: {}", id, p.sequence, e.what());
      std::lock_guard lock(mutex);
      ++stats.encode_failures;
      return;
    }
    if (frame.data.empty() || frame.data.size() > base::core::max_frame_bytes) {
      std::lock_guard lock(mutex);
      ++stats.encode_failures;
      return;
    }
  }
  {
    std::lock_guard lock(mutex);
    ++stats.frames_delivered;
  }
  sink(base::core::DeviceMessage{id, std::move(frame)});
}

void LibcameraCamera::Impl::release_all() {
  requests.clear();
  for (auto& m : mappings) munmap(m.addr, m.length);
  mappings.clear();
  planes.clear();
  if (allocator && stream) allocator->free(stream);
  allocator.reset();
  if (camera && acquired) camera->release();
  acquired = false;
  camera.reset();
}

LibcameraCamera::LibcameraCamera(const LibcameraManager& manager, LibcameraCameraConfig config)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.config = std::move(config);
  const auto& c = d.config;
  if (c.width_px <= 0 || c.height_px <= 0 || c.width_px > base::core::max_frame_dimension_px || c.height_px > base::core::max_frame_dimension_px ||
      !(c.fps >= 0.0 && c.fps <= 1000.0) || c.buffer_count < 2 || c.buffer_count > 16 || c.queue_depth < 1 ||
      c.queue_depth > 16) {
    throw std::invalid_argument(fmt::format("LibcameraCamera {}: size {}x{}, fps {}, {} buffers or queue depth {} "
                                            "out of range", c.camera_id, c.width_px, c.height_px, c.fps,
                                            c.buffer_count, c.queue_depth));
  }
  if (!d.config.encoder) d.config.encoder = make_jpeg_encoder(90);
  d.id = bounded_device_id(c.camera_id);
  try {
    d.camera = manager.impl().manager.get(c.camera_id);
    if (!d.camera) {
      std::string known;
      for (const auto& cam : manager.cameras()) known += (known.empty() ? "" : ", ") + cam.id;
      throw base::core::InputError(c.camera_id, fmt::format("no such libcamera camera ({} camera(s) present{}{})",
                                                manager.cameras().size(), known.empty() ? "" : ": ", known));
    }
    if (const int err = d.camera->acquire(); err != 0) {
      throw base::core::InputError(c.camera_id, fmt::format("cannot acquire the camera: {}", std::strerror(-err)));
    }
    d.acquired = true;
    const libcamera::StreamRole role = c.role == LibcameraRole::viewfinder ? libcamera::StreamRole::Viewfinder
                                                                          : libcamera::StreamRole::VideoRecording;
    d.cam_config = d.camera->generateConfiguration({role});
    if (!d.cam_config || d.cam_config->empty()) {
      throw base::core::InputError(c.camera_id, "the camera offers no stream for the requested role");
    }
    libcamera::StreamConfiguration& sc = d.cam_config->at(0);
    const auto offered = sc.formats().pixelformats();
    auto offers = [&](const libcamera::PixelFormat& f) {
      return std::find(offered.begin(), offered.end(), f) != offered.end();
    };
    std::optional<libcamera::PixelFormat> chosen;
    for (const auto& f : {libcamera::formats::MJPEG, libcamera::formats::YUYV, libcamera::formats::NV12}) {
      if (offers(f)) {
        chosen = f;
        break;
      }
    }
    if (!chosen) {
      std::string list;
      for (const auto& f : offered) list += (list.empty() ? "" : ", ") + f.toString();
      throw base::core::InputError(c.camera_id, fmt::format("offers {} for this role, not MJPEG, YUYV or NV12",
                                                list.empty() ? "no format" : list));
    }
    sc.pixelFormat = *chosen;
    sc.size = libcamera::Size(static_cast<unsigned>(c.width_px), static_cast<unsigned>(c.height_px));
    sc.bufferCount = static_cast<unsigned>(c.buffer_count);
    const auto status = d.cam_config->validate();
    if (status == libcamera::CameraConfiguration::Invalid) {
      throw base::core::InputError(c.camera_id, fmt::format("libcamera rejects {} {}x{}", chosen->toString(), c.width_px, c.height_px));
    }
    if (sc.pixelFormat != libcamera::formats::MJPEG && sc.pixelFormat != libcamera::formats::YUYV &&
        sc.pixelFormat != libcamera::formats::NV12) {
      throw base::core::InputError(c.camera_id, fmt::format("libcamera changed the format to {}", sc.pixelFormat.toString()));
    }
    if (status == libcamera::CameraConfiguration::Adjusted) {
      spdlog::warn("{}: asked for {} {}x{}, libcamera gives {}", c.camera_id, chosen->toString(), c.width_px,
                   c.height_px, sc.toString());
    }
    if (const int err = d.camera->configure(d.cam_config.get()); err != 0) {
      throw base::core::InputError(c.camera_id, fmt::format("configure {} failed: {}", sc.toString(), std::strerror(-err)));
    }
    d.stream = sc.stream();
    d.format = sc.pixelFormat;
    d.width = static_cast<int>(sc.size.width);
    d.height = static_cast<int>(sc.size.height);
    d.stride = sc.stride;
    if (!d.is_jpeg() && raw_image_bytes(d.format == libcamera::formats::YUYV ? RawPixelFormat::yuyv : RawPixelFormat::nv12,
                                        d.width, d.height, d.stride) == 0) {
      throw base::core::InputError(c.camera_id, fmt::format("unusable geometry {}", sc.toString()));
    }
    d.allocator = std::make_unique<libcamera::FrameBufferAllocator>(d.camera);
    if (d.allocator->allocate(d.stream) < 0) throw base::core::InputError(c.camera_id, "cannot allocate frame buffers");
    const auto& buffers = d.allocator->buffers(d.stream);
    for (std::size_t i = 0; i < buffers.size(); ++i) {
      libcamera::FrameBuffer* fb = buffers[i].get();
      fb->setCookie(i);
      std::vector<Impl::PlaneView> views;
      for (const auto& plane : fb->planes()) {
        const std::size_t len = static_cast<std::size_t>(plane.offset) + plane.length;
        if (plane.offset == libcamera::FrameBuffer::Plane::kInvalidOffset || len > base::core::max_frame_bytes * 4) {
          throw base::core::InputError(c.camera_id, fmt::format("buffer {} has an unusable plane layout", i));
        }
        void* addr = mmap(nullptr, len, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
        if (addr == map_failed) throw base::core::InputError(c.camera_id, fmt::format("mmap of buffer {} failed: {}", i, std::strerror(errno)));
        d.mappings.push_back({addr, len});
        views.push_back({static_cast<const std::uint8_t*>(addr) + plane.offset, plane.length});
      }
      d.planes.push_back(std::move(views));
      auto request = d.camera->createRequest(i);
      if (!request || request->addBuffer(d.stream, fb) != 0) {
        throw base::core::InputError(c.camera_id, fmt::format("cannot create a request for buffer {}", i));
      }
      d.requests.push_back(std::move(request));
    }
  } catch (...) {
    d.release_all();
    throw;
  }
  spdlog::info("{}: libcamera {} {}x{} stride {}", d.id, d.format.toString(), d.width, d.height, d.stride);
}

LibcameraCamera::~LibcameraCamera() {
  stop();
  impl_->release_all();
}

const std::string& LibcameraCamera::device_id() const { return impl_->id; }
std::string LibcameraCamera::pixel_format() const { return impl_->format.toString(); }
int LibcameraCamera::width_px() const { return impl_->width; }
int LibcameraCamera::height_px() const { return impl_->height; }

LibcameraStats LibcameraCamera::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

void LibcameraCamera::start(MessageSink sink) {
  Impl& d = *impl_;
  if (d.running || d.worker.joinable()) throw std::logic_error(fmt::format("LibcameraCamera {}: already started", d.id));
  d.sink = std::move(sink);
  {
    base::core::DeviceHello hello;
    hello.t.host_ns = hello.t.device_ns = host_monotonic_ns();
    hello.kind = "camera";
    hello.make = "libcamera";
    hello.model = d.camera->properties().get(libcamera::properties::Model).value_or("");
    hello.serial = d.id;
    hello.platform = "rig";
    d.sink(base::core::DeviceMessage{d.id, std::move(hello)});
  }
  d.worker = std::jthread([&d](std::stop_token st) {
    for (;;) {
      Impl::Pending p;
      {
        std::unique_lock lock(d.mutex);
        if (!d.cv.wait(lock, st, [&] { return !d.queue.empty(); })) return;
        p = std::move(d.queue.front());
        d.queue.pop_front();
      }
      try {
        d.deliver(std::move(p));
      } catch (const std::exception& e) {  // a throwing sink must not terminate the daemon
        spdlog::error("{}: frame delivery failed: {}", d.id, e.what());
      }
    }
  });
  d.camera->requestCompleted.connect(&d, &Impl::on_request_complete);
  libcamera::ControlList controls(d.camera->controls());
  if (d.config.fps > 0.0 && d.camera->controls().count(&libcamera::controls::FrameDurationLimits) > 0) {
    const auto frame_us = static_cast<std::int64_t>(std::llround(1e6 / d.config.fps));
    const std::array<std::int64_t, 2> limits{frame_us, frame_us};
    controls.set(libcamera::controls::FrameDurationLimits, libcamera::Span<const std::int64_t, 2>(limits));
  } else if (d.config.fps > 0.0) {
    spdlog::warn("{}: the camera has no FrameDurationLimits control; running at its own rate", d.id);
  }
  d.running = true;
  try {
    if (const int err = d.camera->start(&controls); err != 0) {
      throw base::core::InputError(d.id, fmt::format("cannot start capture: {}", std::strerror(-err)));
    }
    for (auto& r : d.requests) {
      if (const int err = d.camera->queueRequest(r.get()); err != 0) {
        d.camera->stop();
        throw base::core::InputError(d.id, fmt::format("cannot queue a request: {}", std::strerror(-err)));
      }
    }
  } catch (...) {
    d.running = false;
    d.camera->requestCompleted.disconnect(&d);
    d.worker.request_stop();
    d.worker.join();
    throw;
  }
}

void LibcameraCamera::stop() {
  Impl& d = *impl_;
  if (d.running.exchange(false)) {
    d.camera->stop();  // completes every pending request as cancelled
    d.camera->requestCompleted.disconnect(&d);
  }
  if (d.worker.joinable()) {
    d.worker.request_stop();
    d.worker.join();
  }
  std::lock_guard lock(d.mutex);
  d.queue.clear();
}

} // namespace ave::devices::rig
