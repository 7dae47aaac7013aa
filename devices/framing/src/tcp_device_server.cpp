#include "devices/framing/tcp_device_server.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/ip_address.hpp"
#include "socket_util.hpp"

#include <spdlog/spdlog.h>

#include <arpa/inet.h>
#include <malloc.h>
#include <cerrno>
#include <cstring>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <stdexcept>

namespace ave::devices::framing {

using framing::DecodedPacket;
using framing::HelloAck;
using framing::HelloStatus;
using Clock = std::chrono::steady_clock;

const char* to_string(DisconnectReason reason) {
  switch (reason) {
  case DisconnectReason::peer_closed: return "peer closed";
  case DisconnectReason::peer_closed_mid_packet: return "peer closed in the middle of a packet";
  case DisconnectReason::read_error: return "read error";
  case DisconnectReason::bad_token: return "bad token";
  case DisconnectReason::hello_timeout: return "no HELLO in time";
  case DisconnectReason::not_authenticated: return "data before an accepted HELLO";
  case DisconnectReason::malformed_hello: return "malformed HELLO";
  case DisconnectReason::unsupported_version: return "HELLO of an unsupported protocol version";
  case DisconnectReason::refused_device: return "no room for another device";
  case DisconnectReason::no_data: return "nothing but heartbeats in time";
  case DisconnectReason::idle_timeout: return "no complete packet in time";
  case DisconnectReason::garbage: return "too many invalid bytes";
  case DisconnectReason::replaced: return "replaced by a new connection of the same device";
  case DisconnectReason::server_full: return "server full";
  case DisconnectReason::server_stopped: return "server stopped";
  }
  return "unknown";
}

namespace {

constexpr std::size_t max_outbox_bytes = 256 * 1024;

std::int64_t host_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

// Length-independent in time for a given required token: every byte of the longer string is
// visited whatever matches.
bool constant_time_equal(const std::string& given, const std::string& required) {
  const std::size_t n = std::max(given.size(), required.size());
  unsigned diff = given.size() == required.size() ? 0U : 1U;
  for (std::size_t i = 0; i < n; ++i) {
    const auto a = i < given.size() ? static_cast<unsigned char>(given[i]) : 0U;
    const auto b = i < required.size() ? static_cast<unsigned char>(required[i]) : 0U;
    diff |= a ^ b;
  }
  return diff == 0;
}

struct Connection {
  detail::Fd fd;
  ConnectionStats stats;
  framing::StreamDecoder decoder;
  Clock::time_point connected_at;
  Clock::time_point last_valid;
  Clock::time_point last_data;  // the last packet other than a heartbeat
  std::uint64_t accepted_seen = 0;
  std::uint64_t skipped_at_last_valid = 0;
  std::vector<std::uint8_t> outbox;
  framing::Encoder encoder;
  bool closing = false;
  DisconnectReason close_reason = DisconnectReason::peer_closed;

  Connection(detail::Fd f, std::string peer, std::size_t chunk)
      : fd(std::move(f)), decoder("tcp:" + peer, chunk), connected_at(Clock::now()), last_valid(connected_at), last_data(connected_at) {
    stats.peer = std::move(peer);
    stats.device = decoder.device_id();
  }
};

} // namespace

struct TcpDeviceServer::Impl {
  TcpDeviceServerOptions opt;
  MessageCallback on_message;
  EventCallback on_event;
  AdmitCallback admit;
  detail::Fd listen_fd;
  detail::Fd wake_fd;
  std::atomic<bool> stopping{false};
  std::vector<std::unique_ptr<Connection>> conns;  // I/O thread only
  std::vector<std::uint8_t> read_buf;
  std::vector<base::core::DeviceMessage> batch;

  mutable std::mutex mu;  // guards everything below
  std::vector<ConnectionStats> snapshot;
  TcpDeviceServerCounters counters;
  std::vector<std::pair<std::string, framing::Packet>> outgoing;  // (device, packet) from send_to

  void run();
  void accept_new();
  void read_from(Connection& c);
  void handle(Connection& c, DecodedPacket&& p);
  void queue(Connection& c, const framing::Packet& p);
  void refuse_hello(Connection& c, HelloStatus status, const std::string& message, DisconnectReason reason);
  void flush(Connection& c);
  void close(Connection& c, DisconnectReason reason);
  void emit(ConnectionEvent::Kind kind, const Connection& c, DisconnectReason reason = DisconnectReason::peer_closed);
  void deliver(Connection& c);
  void check_timeouts();
  void publish();
  void take_outgoing();
};

TcpDeviceServer::TcpDeviceServer(TcpDeviceServerOptions options, MessageCallback on_message, EventCallback on_event,
                                 AdmitCallback admit)
    : impl_(std::make_unique<Impl>()) {
  auto& m = *impl_;
  m.opt = std::move(options);
  m.on_message = std::move(on_message);
  m.on_event = std::move(on_event);
  m.admit = std::move(admit);
  if (!m.on_message) throw std::invalid_argument("TcpDeviceServer: a message callback is required");
  const auto parsed = base::core::parse_ip_endpoint(m.opt.bind_address, m.opt.port);
  if (!parsed) {
    throw std::invalid_argument("TcpDeviceServer: bind address '" + m.opt.bind_address + "' is not an IPv4 or IPv6 address");
  }
  const base::core::IpEndpoint& endpoint = *parsed;
  const bool loopback = base::core::is_loopback(endpoint.storage);
  if (m.opt.required_token.size() > framing::max_token_bytes) {
    throw std::invalid_argument("TcpDeviceServer: the token is over 256 bytes");
  }
  if (!loopback && m.opt.required_token.size() < 16) {
    throw std::invalid_argument("TcpDeviceServer: binding " + m.opt.bind_address +
                                " (not loopback) needs a required_token of at least 16 bytes");
  }
  if (m.opt.max_connections == 0) throw std::invalid_argument("TcpDeviceServer: max_connections must be >= 1");
  m.opt.read_buffer_bytes = std::max<std::size_t>(m.opt.read_buffer_bytes, 4096);
  m.read_buf.resize(m.opt.read_buffer_bytes);

  const std::string where = "tcp:" + m.opt.bind_address + ":" + std::to_string(m.opt.port);
  m.listen_fd = detail::Fd(::socket(endpoint.family(), SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!m.listen_fd) throw base::core::OutputError(where, std::string("socket: ") + std::strerror(errno));
  const int one = 1;
  ::setsockopt(m.listen_fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (endpoint.family() == AF_INET6) ::setsockopt(m.listen_fd.get(), IPPROTO_IPV6, IPV6_V6ONLY, &one, sizeof one);
  if (::bind(m.listen_fd.get(), reinterpret_cast<const sockaddr*>(&endpoint.storage), endpoint.length) != 0) {
    throw base::core::OutputError(where, std::string("bind: ") + std::strerror(errno));
  }
  if (::listen(m.listen_fd.get(), 16) != 0) throw base::core::OutputError(where, std::string("listen: ") + std::strerror(errno));
  sockaddr_storage bound{};
  socklen_t len = sizeof bound;
  ::getsockname(m.listen_fd.get(), detail::as_sockaddr(&bound), &len);
  port_ = bound.ss_family == AF_INET6 ? ntohs(reinterpret_cast<const sockaddr_in6*>(&bound)->sin6_port)
                                      : ntohs(reinterpret_cast<const sockaddr_in*>(&bound)->sin_port);
  m.wake_fd = detail::Fd(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
  if (!m.wake_fd) throw base::core::OutputError(where, std::string("eventfd: ") + std::strerror(errno));
  spdlog::info("devices: framed-protocol server listening on {}:{}{}", m.opt.bind_address, port_,
               m.opt.required_token.empty() ? "" : " (token required)");
  thread_ = std::thread([this] { impl_->run(); });
}

TcpDeviceServer::~TcpDeviceServer() { stop(); }

void TcpDeviceServer::stop() {
  if (!thread_.joinable()) return;
  impl_->stopping = true;
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto n = ::write(impl_->wake_fd.get(), &one, sizeof one);
  thread_.join();
}

std::size_t TcpDeviceServer::send_to(const std::string& device, const framing::Packet& packet) {
  (void)framing::encode_packet(packet, 0);  // throws on the caller's thread if a limit is broken
  std::size_t n = 0;
  {
    std::lock_guard lock(impl_->mu);
    for (const auto& s : impl_->snapshot) n += s.device == device ? 1 : 0;
    if (n == 0) return 0;
    impl_->outgoing.emplace_back(device, packet);
  }
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto w = ::write(impl_->wake_fd.get(), &one, sizeof one);
  return n;
}

TcpDeviceServerCounters TcpDeviceServer::counters() const {
  std::lock_guard lock(impl_->mu);
  return impl_->counters;
}

std::vector<ConnectionStats> TcpDeviceServer::connections() const {
  std::lock_guard lock(impl_->mu);
  return impl_->snapshot;
}

void TcpDeviceServer::Impl::emit(ConnectionEvent::Kind kind, const Connection& c, DisconnectReason reason) {
  if (!on_event) return;
  ConnectionEvent e;
  e.kind = kind;
  e.stats = c.stats;
  e.stats.decoder = c.decoder.counters();
  e.reason = reason;
  try {
    on_event(e);
  } catch (const std::exception& ex) {
    spdlog::error("devices: connection event callback for {} threw: {}", c.stats.device, ex.what());
  }
}

void TcpDeviceServer::Impl::publish() {
  std::lock_guard lock(mu);
  snapshot.clear();
  for (const auto& c : conns) {
    if (c->closing) continue;
    snapshot.push_back(c->stats);
    snapshot.back().decoder = c->decoder.counters();
  }
}

void TcpDeviceServer::Impl::queue(Connection& c, const framing::Packet& p) {
  if (c.outbox.size() > max_outbox_bytes) {
    spdlog::warn("devices: {} does not read what the host sends; dropping a {} packet", c.stats.device,
                 framing::message_type_name(static_cast<std::uint8_t>(framing::message_type(p))));
    return;
  }
  c.encoder.encode(p, c.outbox);
  flush(c);
}

void TcpDeviceServer::Impl::flush(Connection& c) {
  while (!c.outbox.empty()) {
    const ssize_t n = ::send(c.fd.get(), c.outbox.data(), c.outbox.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n <= 0) return;  // EAGAIN: POLLOUT resumes; an error shows up as a failed read
    c.outbox.erase(c.outbox.begin(), c.outbox.begin() + n);
  }
}

void TcpDeviceServer::Impl::close(Connection& c, DisconnectReason reason) {
  if (c.closing) return;
  c.closing = true;
  c.close_reason = reason;
}

void TcpDeviceServer::Impl::accept_new() {
  for (;;) {
    sockaddr_storage peer{};
    socklen_t len = sizeof peer;
    detail::Fd fd(::accept4(listen_fd.get(), detail::as_sockaddr(&peer), &len, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (!fd) return;
    const std::string peer_name = base::core::endpoint_text(peer);
    const auto open = static_cast<std::size_t>(
        std::count_if(conns.begin(), conns.end(), [](const auto& c) { return !c->closing; }));
    auto c = std::make_unique<Connection>(std::move(fd), peer_name, opt.read_buffer_bytes);
    if (open >= opt.max_connections) {
      spdlog::warn("devices: refusing {} (server full: {} connections)", peer_name, open);
      {
        std::lock_guard lock(mu);
        ++counters.connections_refused;
      }
      // Told at once, before its HELLO: a refused phone should not wait for a slot that never comes.
      HelloAck ack;
      ack.status = HelloStatus::server_full;
      ack.host_time_ns = host_now_ns();
      ack.message = "server full: " + std::to_string(open) + " connections";
      c->encoder.encode(ack, c->outbox);
      flush(*c);
      emit(ConnectionEvent::Kind::disconnected, *c, DisconnectReason::server_full);
      continue;  // the Fd closes it
    }
    const int one = 1;
    ::setsockopt(c->fd.get(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    spdlog::info("devices: {} connected", peer_name);
    {
      std::lock_guard lock(mu);
      ++counters.connections_accepted;
    }
    emit(ConnectionEvent::Kind::connected, *c);
    conns.push_back(std::move(c));
  }
}

void TcpDeviceServer::Impl::refuse_hello(Connection& c, HelloStatus status, const std::string& message, DisconnectReason reason) {
  spdlog::warn("devices: {} ({}): {}; closing", c.stats.peer, c.stats.device, message);
  HelloAck ack;
  ack.status = status;
  ack.host_time_ns = host_now_ns();
  ack.message = message.substr(0, framing::max_message_text_bytes);
  queue(c, ack);
  close(c, reason);
  std::lock_guard lock(mu);
  ++counters.hellos_rejected;
}

void TcpDeviceServer::Impl::handle(Connection& c, DecodedPacket&& p) {
  const bool token_required = !opt.required_token.empty();
  if (!std::holds_alternative<framing::Heartbeat>(p.packet)) c.last_data = Clock::now();
  if (auto* hello = std::get_if<framing::Hello>(&p.packet)) {
    HelloAck ack;
    ack.host_time_ns = host_now_ns();
    if (token_required && !constant_time_equal(hello->auth_token, opt.required_token)) {
      spdlog::warn("devices: {} ({}) sent a HELLO with a wrong token", c.stats.peer, p.device);
      ack.status = HelloStatus::bad_token;
      ack.message = "wrong or missing token";
      queue(c, ack);
      close(c, DisconnectReason::bad_token);
      return;
    }
    if (admit && !admit(p.device)) {
      refuse_hello(c, HelloStatus::server_full, "no room for device " + p.device.substr(0, 128), DisconnectReason::refused_device);
      return;
    }
    c.stats.authenticated = true;
    if (p.device != c.stats.device) {
      for (auto& other : conns) {
        if (other.get() != &c && !other->closing && other->stats.device == p.device) {
          spdlog::info("devices: {} reconnected from {}; closing its old connection from {}", p.device, c.stats.peer,
                       other->stats.peer);
          close(*other, DisconnectReason::replaced);
        }
      }
    }
    c.stats.device = p.device;
    ack.device_id = p.device;
    queue(c, ack);
    spdlog::info("devices: {} is {} {} {} ({})", c.stats.peer, hello->make, hello->model, p.device, hello->platform);
    emit(ConnectionEvent::Kind::hello, c);
  } else if (!c.stats.authenticated) {
    // The HELLO is the first packet of every connection (PROTOCOL.md §3.1): a slot and an id are
    // for a device that said who it is.
    close(c, DisconnectReason::not_authenticated);
    return;
  }
  framing::append_device_messages(std::move(p.packet), p.device, p.host_ns, batch);
}

void TcpDeviceServer::Impl::deliver(Connection& c) {
  for (auto& m : batch) {
    try {
      on_message(std::move(m));
    } catch (const std::exception& ex) {
      spdlog::error("devices: message callback for {} threw: {}", c.stats.device, ex.what());
    }
    ++c.stats.messages_delivered;
  }
  {
    std::lock_guard lock(mu);
    counters.messages_delivered += batch.size();
  }
  batch.clear();
}

void TcpDeviceServer::Impl::read_from(Connection& c) {
  const ssize_t n = ::recv(c.fd.get(), read_buf.data(), read_buf.size(), 0);
  if (n == 0) {
    close(c, c.decoder.buffered_bytes() > 0 ? DisconnectReason::peer_closed_mid_packet : DisconnectReason::peer_closed);
    return;
  }
  if (n < 0) {
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) close(c, DisconnectReason::read_error);
    return;
  }
  const std::uint64_t rejected_before = c.decoder.counters().rejected_packets();
  c.decoder.push(std::span<const std::uint8_t>(read_buf.data(), static_cast<std::size_t>(n)), host_now_ns());
  const auto& dc = c.decoder.counters();
  if (dc.packets_accepted != c.accepted_seen) {
    c.accepted_seen = dc.packets_accepted;
    c.last_valid = Clock::now();
    c.skipped_at_last_valid = dc.bytes_skipped;
  }
  {
    std::lock_guard lock(mu);
    counters.packets_rejected += dc.rejected_packets() - rejected_before;
  }
  // A refused HELLO before the accepted one is answered (status 2 or 4) and ends the connection;
  // one after it is only counted (the decoder did), the stream goes on.
  while (auto rejected = c.decoder.pop_rejected_hello()) {
    if (c.stats.authenticated || c.closing) continue;
    const bool version = rejected->status == HelloStatus::unsupported_version;
    refuse_hello(c, rejected->status, (version ? "unsupported HELLO: " : "malformed HELLO: ") + rejected->reason,
                 version ? DisconnectReason::unsupported_version : DisconnectReason::malformed_hello);
  }
  while (!c.closing) {
    auto p = c.decoder.pop_packet();
    if (!p) break;
    handle(c, std::move(*p));
  }
  if (!c.closing) c.stats.device = c.stats.authenticated ? c.stats.device : c.decoder.device_id();
  deliver(c);
  if (!c.closing && dc.bytes_skipped - c.skipped_at_last_valid > opt.max_garbage_bytes) {
    spdlog::warn("devices: {} sent {} invalid bytes since its last valid packet; closing", c.stats.device,
                 dc.bytes_skipped - c.skipped_at_last_valid);
    close(c, DisconnectReason::garbage);
  }
}

void TcpDeviceServer::Impl::check_timeouts() {
  const auto now = Clock::now();
  for (auto& c : conns) {
    if (c->closing) continue;
    if (!c->stats.authenticated && now - c->connected_at > opt.hello_timeout) {
      close(*c, DisconnectReason::hello_timeout);
    } else if (now - c->last_valid > opt.idle_timeout) {
      close(*c, DisconnectReason::idle_timeout);
    } else if (now - c->last_data > opt.data_timeout) {
      close(*c, DisconnectReason::no_data);
    }
  }
}

void TcpDeviceServer::Impl::take_outgoing() {
  std::vector<std::pair<std::string, framing::Packet>> todo;
  {
    std::lock_guard lock(mu);
    todo.swap(outgoing);
  }
  for (const auto& [device, packet] : todo) {
    for (auto& c : conns) {
      if (!c->closing && c->stats.device == device) queue(*c, packet);
    }
  }
}

void TcpDeviceServer::Impl::run() {
  std::vector<pollfd> fds;
  bool big_buffer_freed = false;
  while (!stopping) {
    fds.clear();
    fds.push_back({listen_fd.get(), POLLIN, 0});
    fds.push_back({wake_fd.get(), POLLIN, 0});
    for (const auto& c : conns) {
      fds.push_back({c->fd.get(), static_cast<short>(POLLIN | (c->outbox.empty() ? 0 : POLLOUT)), 0});
    }
    const int ready = ::poll(fds.data(), fds.size(), 50);
    if (ready < 0 && errno != EINTR) {
      spdlog::error("devices: poll failed: {}", std::strerror(errno));
      break;
    }
    const auto round_start = Clock::now();
    if (fds[1].revents & POLLIN) {
      std::uint64_t v = 0;
      [[maybe_unused]] const auto n = ::read(wake_fd.get(), &v, sizeof v);
      take_outgoing();
    }
    const std::size_t polled = fds.size() - 2;  // connections accepted below are polled next round
    for (std::size_t i = 0; i < polled; ++i) {
      Connection& c = *conns[i];
      const short re = fds[i + 2].revents;
      if (c.closing) continue;
      if (re & POLLOUT) flush(c);
      if (re & (POLLIN | POLLHUP | POLLERR)) read_from(c);
    }
    if (fds[0].revents & POLLIN) accept_new();
    // A round that spent long in the callbacks (backpressure) may have left data unread that
    // arrived meanwhile; check the timeouts only after a round that did not block.
    if (Clock::now() - round_start < std::chrono::milliseconds(20)) check_timeouts();
    for (auto it = conns.begin(); it != conns.end();) {
      Connection& c = **it;
      if (!c.closing) {
        ++it;
        continue;
      }
      flush(c);  // a rejected HELLO's ack, best effort
      spdlog::info("devices: {} ({}) disconnected: {}", c.stats.device, c.stats.peer, to_string(c.close_reason));
      const auto r = c.close_reason;
      if (r == DisconnectReason::bad_token || r == DisconnectReason::hello_timeout ||
          r == DisconnectReason::not_authenticated) {
        std::lock_guard lock(mu);
        ++counters.auth_failures;
      }
      emit(ConnectionEvent::Kind::disconnected, c, r);
      big_buffer_freed = big_buffer_freed || c.decoder.buffer_capacity() > (1U << 20);
      it = conns.erase(it);
    }
    // A connection that held most of a 16 MiB frame leaves that much in malloc's free lists;
    // hand it back to the system, so memory after an attack is what it was before.
    if (big_buffer_freed) {
      ::malloc_trim(0);
      big_buffer_freed = false;
    }
    publish();
  }
  for (auto& c : conns) {
    c->closing = true;
    emit(ConnectionEvent::Kind::disconnected, *c, DisconnectReason::server_stopped);
  }
  conns.clear();
  publish();
}

} // namespace ave::devices::framing
