#pragma once
// An owned file descriptor, and the sockaddr cast the BSD socket API needs.
#include <sys/socket.h>
#include <unistd.h>

#include <utility>

namespace ave::devices::framing::detail {

class Fd {
public:
  Fd() = default;
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() { reset(); }
  Fd(Fd&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  Fd& operator=(Fd&& o) noexcept {
    if (this != &o) {
      reset();
      fd_ = std::exchange(o.fd_, -1);
    }
    return *this;
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  explicit operator bool() const { return fd_ >= 0; }
  void reset() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

private:
  int fd_ = -1;
};

// sockaddr_in is layout-compatible with sockaddr by the socket API's own contract.
template <class T> sockaddr* as_sockaddr(T* p) { return reinterpret_cast<sockaddr*>(p); }

} // namespace ave::devices::framing::detail
