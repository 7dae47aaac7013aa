#pragma once
// Small POSIX socket helpers shared by the publisher and the subscriber.
#include <cstdint>
#include <string>
#include <utility>

#include <sys/socket.h>
#include <unistd.h>

namespace ave::ingest::publish::detail {

// An owned file descriptor.
class Fd {
public:
  Fd() = default;
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() { reset(); }
  Fd(Fd&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  Fd& operator=(Fd&& other) noexcept {
    if (this != &other) {
      reset();
      fd_ = std::exchange(other.fd_, -1);
    }
    return *this;
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  void reset() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

private:
  int fd_ = -1;
};

// errno as text ("Connection refused").
std::string errno_text(int err);

void set_nonblocking(int fd);

// An eventfd another thread signals to wake a poll() loop.
class Waker {
public:
  Waker();
  int fd() const { return fd_.get(); }
  void wake() const;  // async-signal-safe, never blocks
  void drain() const;

private:
  Fd fd_;
};

// A parsed socket address (sockaddr_storage) and its length.
struct SocketAddress {
  sockaddr_storage storage{};
  socklen_t length = 0;
  int family() const { return storage.ss_family; }
  const sockaddr* get() const;
};

// "unix" for AF_UNIX, "1.2.3.4:5" / "[::1]:5" for IP.
std::string peer_text(const SocketAddress& address);

// AF_UNIX address of `path`; throws std::invalid_argument when it does not fit sun_path.
SocketAddress unix_address(const std::string& path);

// IPv4/IPv6 literal and port; throws std::invalid_argument when it does not parse.
SocketAddress ip_address(const std::string& literal, std::uint16_t port);

bool is_loopback(const SocketAddress& address);

std::int64_t monotonic_ns();

} // namespace ave::ingest::publish::detail
