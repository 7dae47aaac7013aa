#pragma once
// The narrow boundary between V4l2Camera and the kernel: one method per VIDIOC_* request that the
// camera uses, plus open/close, mmap and poll. The Linux implementation (make_linux_v4l2_io) is a
// thin wrapper over open(2)/ioctl(2)/mmap(2)/poll(2); tests give V4l2Camera a fake driver.
//
// Every method returns 0 on success or a positive errno value (ENOTTY, EINVAL, ENODEV, EAGAIN,
// ...), exactly as the kernel reports it; no method throws.
#include <linux/videodev2.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace ave::devices::rig {

class V4l2Io {
public:
  virtual ~V4l2Io() = default;

  // Opens `path` read-write, non-blocking. A second open closes the first.
  virtual int open(const std::string& path) = 0;
  virtual void close() = 0;

  virtual int query_capability(v4l2_capability& cap) = 0;  // VIDIOC_QUERYCAP
  virtual int enum_format(v4l2_fmtdesc& desc) = 0;         // VIDIOC_ENUM_FMT (EINVAL past the last)
  virtual int try_format(v4l2_format& fmt) = 0;            // VIDIOC_TRY_FMT
  virtual int set_format(v4l2_format& fmt) = 0;            // VIDIOC_S_FMT (driver adjusts `fmt`)
  virtual int get_parm(v4l2_streamparm& parm) = 0;         // VIDIOC_G_PARM
  virtual int set_parm(v4l2_streamparm& parm) = 0;         // VIDIOC_S_PARM (driver adjusts `parm`)
  virtual int request_buffers(v4l2_requestbuffers& req) = 0;  // VIDIOC_REQBUFS
  virtual int query_buffer(v4l2_buffer& buf) = 0;          // VIDIOC_QUERYBUF
  virtual int queue_buffer(v4l2_buffer& buf) = 0;          // VIDIOC_QBUF
  virtual int dequeue_buffer(v4l2_buffer& buf) = 0;        // VIDIOC_DQBUF (EAGAIN: none ready)
  virtual int stream_on(std::uint32_t type) = 0;           // VIDIOC_STREAMON
  virtual int stream_off(std::uint32_t type) = 0;          // VIDIOC_STREAMOFF

  // mmap(2) of `length` bytes at the buffer's `offset` (PROT_READ, MAP_SHARED); *addr is set on
  // success. unmap releases a mapping returned by map.
  virtual int map(std::size_t length, std::int64_t offset, void** addr) = 0;
  virtual void unmap(void* addr, std::size_t length) = 0;

  // Waits up to `timeout_ms` for a buffer to be ready. 0: ready; ETIMEDOUT: nothing in time;
  // ENODEV: the device is gone (POLLERR/POLLHUP); other errno on failure.
  virtual int poll(int timeout_ms) = 0;
};

// The real thing, over /dev/video*.
std::unique_ptr<V4l2Io> make_linux_v4l2_io();

// V4L2 pixel formats as constants (the kernel's v4l2_fourcc macro is a C cast).
constexpr std::uint32_t make_fourcc(char a, char b, char c, char d) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(a)) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b)) << 8) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(c)) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(d)) << 24);
}
inline constexpr std::uint32_t fourcc_mjpeg = make_fourcc('M', 'J', 'P', 'G');
inline constexpr std::uint32_t fourcc_jpeg = make_fourcc('J', 'P', 'E', 'G');  // a few drivers say JPEG
inline constexpr std::uint32_t fourcc_yuyv = make_fourcc('Y', 'U', 'Y', 'V');

// "MJPG", "YUYV", ... for a V4L2 fourcc (non-printable bytes as '?').
std::string fourcc_to_string(std::uint32_t fourcc);

} // namespace ave::devices::rig
