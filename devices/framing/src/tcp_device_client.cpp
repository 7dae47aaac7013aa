#include "devices/framing/tcp_device_client.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/ip_address.hpp"
#include "socket_util.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>

namespace ave::devices::framing {

struct TcpDeviceClient::Impl {
  std::string name;
  detail::Fd fd;
  framing::Encoder encoder;
  framing::StreamDecoder decoder;
  std::vector<std::uint8_t> out;
  bool closed_by_host = false;
  explicit Impl(std::string n) : name(std::move(n)), decoder(name) {}
};

TcpDeviceClient::TcpDeviceClient(const std::string& host, std::uint16_t port, std::chrono::milliseconds timeout)
    : impl_(std::make_unique<Impl>("tcp:" + host + ":" + std::to_string(port))) {
  const auto endpoint = base::core::parse_ip_endpoint(host, port);
  if (!endpoint) throw base::core::InputError(impl_->name, "not an IPv4 or IPv6 address");
  impl_->fd = detail::Fd(::socket(endpoint->family(), SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!impl_->fd) throw base::core::InputError(impl_->name, std::string("socket: ") + std::strerror(errno));
  if (::connect(impl_->fd.get(), reinterpret_cast<const sockaddr*>(&endpoint->storage), endpoint->length) != 0) {
    if (errno != EINPROGRESS) throw base::core::InputError(impl_->name, std::string("connect: ") + std::strerror(errno));
    pollfd p{impl_->fd.get(), POLLOUT, 0};
    const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
    if (r <= 0) throw base::core::InputError(impl_->name, "connect: timed out");
    int err = 0;
    socklen_t len = sizeof err;
    ::getsockopt(impl_->fd.get(), SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) throw base::core::InputError(impl_->name, std::string("connect: ") + std::strerror(err));
  }
  const int one = 1;
  ::setsockopt(impl_->fd.get(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

TcpDeviceClient::~TcpDeviceClient() = default;
TcpDeviceClient::TcpDeviceClient(TcpDeviceClient&&) noexcept = default;
TcpDeviceClient& TcpDeviceClient::operator=(TcpDeviceClient&&) noexcept = default;

void TcpDeviceClient::send(const framing::Packet& packet) {
  impl_->out.clear();
  impl_->encoder.encode(packet, impl_->out);
  send_raw(impl_->out);
}

void TcpDeviceClient::send_raw(std::span<const std::uint8_t> bytes) {
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t n = ::send(impl_->fd.get(), bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
    if (n > 0) {
      off += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
      pollfd p{impl_->fd.get(), POLLOUT, 0};
      ::poll(&p, 1, 1000);
      continue;
    }
    throw base::core::OutputError(impl_->name, std::string("send: ") + (n < 0 ? std::strerror(errno) : "connection closed"));
  }
}

std::uint32_t TcpDeviceClient::next_sequence() const { return impl_->encoder.next_sequence(); }
void TcpDeviceClient::set_next_sequence(std::uint32_t sequence) { impl_->encoder = framing::Encoder(sequence); }

std::optional<framing::Packet> TcpDeviceClient::receive(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::array<std::uint8_t, 4096> buf{};
  for (;;) {
    if (auto p = impl_->decoder.pop_packet()) return std::move(p->packet);
    if (impl_->closed_by_host || !impl_->fd) return std::nullopt;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return std::nullopt;
    pollfd p{impl_->fd.get(), POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
    const ssize_t n = ::recv(impl_->fd.get(), buf.data(), buf.size(), 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
      impl_->closed_by_host = true;
    } else if (n > 0) {
      impl_->decoder.push(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)), 0);
    }
  }
}

bool TcpDeviceClient::host_closed() const { return impl_->closed_by_host; }

void TcpDeviceClient::shutdown_send() {
  if (impl_->fd) ::shutdown(impl_->fd.get(), SHUT_WR);
}

void TcpDeviceClient::close() { impl_->fd.reset(); }

} // namespace ave::devices::framing
