#include "socket_util.hpp"

#include "ave/base/core/ip_address.hpp"

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/eventfd.h>
#include <sys/un.h>

namespace ave::ingest::publish::detail {

std::string errno_text(int err) {
  std::array<char, 256> buf{};
  // GNU strerror_r returns the message (possibly not in buf).
  return ::strerror_r(err, buf.data(), buf.size());
}

void set_nonblocking(int fd) {
  const int flags = ::fcntl(fd, F_GETFL, 0);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0)
    throw std::runtime_error("fcntl(O_NONBLOCK): " + errno_text(errno));
}

Waker::Waker() : fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) {
  if (!fd_.valid()) throw std::runtime_error("eventfd: " + errno_text(errno));
}

void Waker::wake() const {
  const std::uint64_t one = 1;
  // EAGAIN means the counter is already non-zero: the loop wakes anyway.
  [[maybe_unused]] const auto n = ::write(fd_.get(), &one, sizeof one);
}

void Waker::drain() const {
  std::uint64_t value = 0;
  [[maybe_unused]] const auto n = ::read(fd_.get(), &value, sizeof value);
}

const sockaddr* SocketAddress::get() const {
  // sockaddr_storage is the type the sockets API casts from; this is its documented use.
  return reinterpret_cast<const sockaddr*>(&storage);
}

std::string peer_text(const SocketAddress& a) {
  return a.family() == AF_UNIX ? std::string("unix") : base::core::endpoint_text(a.storage);
}

SocketAddress unix_address(const std::string& path) {
  sockaddr_un un{};
  if (path.empty() || path.size() >= sizeof un.sun_path)
    throw std::invalid_argument("a socket path must have 1 to " + std::to_string(sizeof un.sun_path - 1) +
                                " bytes, this one has " + std::to_string(path.size()));
  un.sun_family = AF_UNIX;
  std::memcpy(un.sun_path, path.data(), path.size());
  SocketAddress a;
  std::memcpy(&a.storage, &un, sizeof un);
  a.length = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + path.size() + 1);
  return a;
}

SocketAddress ip_address(const std::string& literal, std::uint16_t port) {
  const auto e = base::core::parse_ip_endpoint(literal, port);
  if (!e) throw std::invalid_argument("'" + literal + "' is not an IPv4 or IPv6 address");
  SocketAddress a;
  a.storage = e->storage;
  a.length = e->length;
  return a;
}

bool is_loopback(const SocketAddress& a) { return a.family() == AF_UNIX || base::core::is_loopback(a.storage); }

std::int64_t monotonic_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

} // namespace ave::ingest::publish::detail
