#pragma once
// An owned file descriptor, and the sockaddr cast the BSD socket API needs.
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <string>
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

// An IPv4 or IPv6 address literal with a port, ready for bind() or connect().
struct IpEndpoint {
  sockaddr_storage storage{};
  socklen_t length = 0;
  int family = AF_UNSPEC;
  bool loopback = false;  // 127.0.0.0/8, ::1 or ::ffff:127.x.y.z
};
// False when `address` is not an IPv4 or IPv6 literal.
bool parse_ip_endpoint(const std::string& address, std::uint16_t port, IpEndpoint& out);
// "a.b.c.d:port" or "[v6]:port" of a peer's address.
std::string endpoint_text(const sockaddr_storage& address);

} // namespace ave::devices::framing::detail
