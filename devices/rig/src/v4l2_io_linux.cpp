// The real V4l2Io. The VIDIOC_* request macros expand to C casts (_IOWR), so they are turned into
// constants here, once, with -Wold-style-cast silenced only around them.
#include "devices/rig/v4l2_io.hpp"
#include "map_failed.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>

namespace ave::devices::rig {
namespace {

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wold-style-cast"
constexpr unsigned long req_querycap = VIDIOC_QUERYCAP;
constexpr unsigned long req_enum_fmt = VIDIOC_ENUM_FMT;
constexpr unsigned long req_try_fmt = VIDIOC_TRY_FMT;
constexpr unsigned long req_s_fmt = VIDIOC_S_FMT;
constexpr unsigned long req_g_parm = VIDIOC_G_PARM;
constexpr unsigned long req_s_parm = VIDIOC_S_PARM;
constexpr unsigned long req_reqbufs = VIDIOC_REQBUFS;
constexpr unsigned long req_querybuf = VIDIOC_QUERYBUF;
constexpr unsigned long req_qbuf = VIDIOC_QBUF;
constexpr unsigned long req_dqbuf = VIDIOC_DQBUF;
constexpr unsigned long req_streamon = VIDIOC_STREAMON;
constexpr unsigned long req_streamoff = VIDIOC_STREAMOFF;
#pragma GCC diagnostic pop

class LinuxV4l2Io final : public V4l2Io {
public:
  ~LinuxV4l2Io() override { close(); }

  int open(const std::string& path) override {
    close();
    fd_ = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    return fd_ < 0 ? errno : 0;
  }
  void close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  int query_capability(v4l2_capability& cap) override { return xioctl(req_querycap, &cap); }
  int enum_format(v4l2_fmtdesc& desc) override { return xioctl(req_enum_fmt, &desc); }
  int try_format(v4l2_format& fmt) override { return xioctl(req_try_fmt, &fmt); }
  int set_format(v4l2_format& fmt) override { return xioctl(req_s_fmt, &fmt); }
  int get_parm(v4l2_streamparm& parm) override { return xioctl(req_g_parm, &parm); }
  int set_parm(v4l2_streamparm& parm) override { return xioctl(req_s_parm, &parm); }
  int request_buffers(v4l2_requestbuffers& req) override { return xioctl(req_reqbufs, &req); }
  int query_buffer(v4l2_buffer& buf) override { return xioctl(req_querybuf, &buf); }
  int queue_buffer(v4l2_buffer& buf) override { return xioctl(req_qbuf, &buf); }
  int dequeue_buffer(v4l2_buffer& buf) override { return xioctl(req_dqbuf, &buf); }
  int stream_on(std::uint32_t type) override {
    int t = static_cast<int>(type);
    return xioctl(req_streamon, &t);
  }
  int stream_off(std::uint32_t type) override {
    int t = static_cast<int>(type);
    return xioctl(req_streamoff, &t);
  }

  int map(std::size_t length, std::int64_t offset, void** addr) override {
    if (fd_ < 0) return EBADF;
    void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, static_cast<off_t>(offset));
    if (p == map_failed) return errno;
    *addr = p;
    return 0;
  }
  void unmap(void* addr, std::size_t length) override {
    if (addr != nullptr) ::munmap(addr, length);
  }

  int poll(int timeout_ms) override {
    if (fd_ < 0) return EBADF;
    pollfd p{fd_, POLLIN, 0};
    for (;;) {
      const int r = ::poll(&p, 1, timeout_ms);
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) return errno;
      if (r == 0) return ETIMEDOUT;
      if ((p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (p.revents & POLLIN) == 0) return ENODEV;
      return 0;
    }
  }

private:
  int xioctl(unsigned long request, void* arg) {
    if (fd_ < 0) return EBADF;
    for (;;) {
      if (::ioctl(fd_, request, arg) == 0) return 0;
      if (errno != EINTR) return errno;
    }
  }
  int fd_ = -1;
};

} // namespace

std::unique_ptr<V4l2Io> make_linux_v4l2_io() { return std::make_unique<LinuxV4l2Io>(); }

std::string fourcc_to_string(std::uint32_t fourcc) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    const auto c = static_cast<char>((fourcc >> (8 * i)) & 0xFF);
    if (c >= 0x20 && c < 0x7F) s[static_cast<std::size_t>(i)] = c;
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

} // namespace ave::devices::rig
