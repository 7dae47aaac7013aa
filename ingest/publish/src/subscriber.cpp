#include "ingest/publish/subscriber.hpp"

#include "ave/base/core/error.hpp"
#include "socket_util.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <netdb.h>
#include <poll.h>

namespace ave::ingest::publish {

std::string Endpoint::to_string() const {
  if (kind == Kind::unix_socket) return path;
  if (host.find(':') != std::string::npos) return fmt::format("[{}]:{}", host, port);
  return fmt::format("{}:{}", host, port);
}

Endpoint parse_endpoint(const std::string& text) {
  Endpoint e;
  if (text.rfind("unix:", 0) == 0) {
    e.path = text.substr(5);
    if (e.path.empty()) throw base::core::InputError(text, "a unix: endpoint needs a path");
    return e;
  }
  if (text.find('/') != std::string::npos) {
    e.path = text;
    return e;
  }
  const auto colon = text.rfind(':');
  if (text.empty() || colon == std::string::npos || colon == 0 || colon + 1 >= text.size())
    throw base::core::InputError(text, "expected a socket path, unix:PATH, HOST:PORT or [IPv6]:PORT");
  std::string host = text.substr(0, colon);
  if (host.front() == '[') {
    if (host.size() < 3 || host.back() != ']') throw base::core::InputError(text, "an IPv6 host must be written [address]:port");
    host = host.substr(1, host.size() - 2);
  } else if (host.find(':') != std::string::npos) {
    throw base::core::InputError(text, "an IPv6 host must be written [address]:port");
  }
  unsigned port = 0;
  const char* begin = text.data() + colon + 1;
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(begin, end, port);
  if (r.ec != std::errc() || r.ptr != end || port < 1 || port > 65535)
    throw base::core::InputError(text, "the port must be a number in 1..65535");
  e.kind = Endpoint::Kind::tcp;
  e.host = std::move(host);
  e.port = static_cast<std::uint16_t>(port);
  return e;
}

namespace {
using detail::Fd;
}

struct Subscriber::Impl {
  SubscriberOptions options;
  detail::Waker waker;
  std::atomic<bool> stopping{false};
  mutable std::mutex mutex;  // state, last_error, counters
  LinkState state = LinkState::connecting;
  std::string last_error;
  ClientCounters counters;
  std::thread thread;

  void set_state(LinkState s, const std::string& why) {
    {
      std::lock_guard lock(mutex);
      state = s;
      if (!why.empty()) last_error = why;
    }
    if (options.on_state) {
      try {
        options.on_state(s, why);
      } catch (const std::exception& e) {
        std::lock_guard lock(mutex);
        ++counters.callback_errors;
        spdlog::warn("publish client {}: on_state: {}", options.endpoint.to_string(), e.what());
      }
    }
  }
  // Runs a user callback; what it throws is logged and counted, never ends the connection.
  template <class Callback, class Arg>
  void invoke(const Callback& callback, const Arg& arg, const char* what) {
    if (!callback) return;
    try {
      callback(arg);
    } catch (const std::exception& e) {
      count([](ClientCounters& c) { ++c.callback_errors; });
      spdlog::warn("publish client {}: {} callback: {}", options.endpoint.to_string(), what, e.what());
    }
  }
  template <class F>
  void count(F&& f) {
    std::lock_guard lock(mutex);
    f(counters);
  }

  // Waits up to `ms` or until stop(); returns false when stopping.
  bool wait(std::chrono::milliseconds ms) {
    pollfd p{waker.fd(), POLLIN, 0};
    ::poll(&p, 1, static_cast<int>(ms.count()));
    return !stopping.load();
  }

  // A connected socket, or nullopt with `why` set.
  std::optional<Fd> connect_once(std::string& why);
  bool connect_address(Fd& fd, const detail::SocketAddress& a, std::string& why);
  bool send_all(int fd, const std::string& bytes, std::string& why);
  // Runs one connection until it ends; returns whether a hello came.
  bool session(Fd fd, std::string& why);
  void run();
};

bool Subscriber::Impl::connect_address(Fd& fd, const detail::SocketAddress& a, std::string& why) {
  fd = Fd(::socket(a.family(), SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0));
  if (!fd.valid()) {
    why = "socket: " + detail::errno_text(errno);
    return false;
  }
  if (::connect(fd.get(), a.get(), a.length) == 0) return true;
  // EAGAIN on a unix socket means its backlog is full (not "in progress"): try again later.
  if (errno != EINPROGRESS) {
    why = "connect: " + detail::errno_text(errno);
    return false;
  }
  pollfd p[2] = {{fd.get(), POLLOUT, 0}, {waker.fd(), POLLIN, 0}};
  const int n = ::poll(p, 2, static_cast<int>(options.connect_timeout.count()));
  if (stopping.load()) {
    why = "stopped";
    return false;
  }
  if (n <= 0 || (p[0].revents & (POLLOUT | POLLERR | POLLHUP)) == 0) {
    why = "connect: timed out";
    return false;
  }
  int err = 0;
  socklen_t len = sizeof err;
  ::getsockopt(fd.get(), SOL_SOCKET, SO_ERROR, &err, &len);
  if (err != 0) {
    why = "connect: " + detail::errno_text(err);
    return false;
  }
  return true;
}

std::optional<Fd> Subscriber::Impl::connect_once(std::string& why) {
  const Endpoint& e = options.endpoint;
  Fd fd;
  if (e.kind == Endpoint::Kind::unix_socket) {
    detail::SocketAddress a;
    try {
      a = detail::unix_address(e.path);
    } catch (const std::invalid_argument& ex) {
      why = ex.what();
      return std::nullopt;
    }
    if (connect_address(fd, a, why)) return fd;
    return std::nullopt;
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const int rc = ::getaddrinfo(e.host.c_str(), std::to_string(e.port).c_str(), &hints, &found);
  if (rc != 0) {
    why = fmt::format("cannot resolve '{}': {}", e.host, ::gai_strerror(rc));
    return std::nullopt;
  }
  const std::unique_ptr<addrinfo, decltype(&::freeaddrinfo)> list(found, &::freeaddrinfo);
  for (const addrinfo* ai = list.get(); ai != nullptr; ai = ai->ai_next) {
    if (ai->ai_addrlen > sizeof(sockaddr_storage)) continue;
    detail::SocketAddress a;
    std::memcpy(&a.storage, ai->ai_addr, ai->ai_addrlen);
    a.length = ai->ai_addrlen;
    if (connect_address(fd, a, why)) return fd;
    if (stopping.load()) break;
  }
  return std::nullopt;
}

bool Subscriber::Impl::send_all(int fd, const std::string& bytes, std::string& why) {
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
    if (n > 0) {
      off += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
      pollfd p[2] = {{fd, POLLOUT, 0}, {waker.fd(), POLLIN, 0}};
      ::poll(p, 2, 1000);
      if (stopping.load()) return false;
      continue;
    }
    why = "send: " + detail::errno_text(errno);
    return false;
  }
  return true;
}

bool Subscriber::Impl::session(Fd fd, std::string& why) {
  const std::string name = options.endpoint.to_string();
  try {
    std::string out;
    if (!options.token.empty()) out += encode(Auth{options.token});
    out += encode(Subscribe{options.devices, options.replay, options.stats});
    if (!send_all(fd.get(), out, why)) return false;
  } catch (const ProtocolError& e) {
    why = std::string("cannot subscribe: ") + e.what();
    return false;
  }
  MessageReader reader;
  bool hello = false;
  char buf[64 * 1024];
  while (!stopping.load()) {
    pollfd p[2] = {{fd.get(), POLLIN, 0}, {waker.fd(), POLLIN, 0}};
    if (::poll(p, 2, -1) < 0 && errno != EINTR) {
      why = "poll: " + detail::errno_text(errno);
      return hello;
    }
    if (stopping.load()) break;
    if ((p[0].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
    const ssize_t n = ::recv(fd.get(), buf, sizeof buf, 0);
    if (n == 0) {
      if (why.empty()) why = reader.buffered() > 0 ? "the server closed the connection inside a message" : "the server closed the connection";
      return hello;
    }
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
      why = "recv: " + detail::errno_text(errno);
      if (reader.buffered() > 0) why += fmt::format(" inside a message ({} bytes of it)", reader.buffered());
      return hello;
    }
    try {
      reader.feed(buf, static_cast<std::size_t>(n));
      while (auto payload = reader.next()) {
        Message msg = decode_message(*payload);
        if (auto* h = std::get_if<Hello>(&msg)) {
          if (h->protocol_version != protocol_version)
            throw ProtocolError(fmt::format("the server speaks protocol version {}, this client {}", h->protocol_version,
                                            protocol_version));
          hello = true;
          count([](ClientCounters& c) { ++c.connects; });
          spdlog::info("publish client: connected to {} (aved {}, world '{}')", name, h->daemon_version,
                       h->world ? h->world->name : std::string());
          set_state(LinkState::connected, {});
          invoke(options.on_hello, *h, "hello");
        } else if (auto* f = std::get_if<PublishedFrame>(&msg)) {
          if (!hello) throw ProtocolError("a posed_frame before the hello");
          count([](ClientCounters& c) { ++c.frames; });
          invoke(options.on_frame, *f, "frame");
        } else if (auto* s = std::get_if<Stats>(&msg)) {
          if (!hello) throw ProtocolError("stats before the hello");
          count([](ClientCounters& c) { ++c.stats; });
          invoke(options.on_stats, *s, "stats");
        } else if (auto* e = std::get_if<ErrorMessage>(&msg)) {
          why = fmt::format("the server refused: {} ({})", e->reason, e->code);
          if (e->code == "auth") count([](ClientCounters& c) { ++c.auth_failures; });
          spdlog::warn("publish client {}: {}", name, why);
        } else if (std::holds_alternative<UnknownMessage>(msg)) {
          count([](ClientCounters& c) { ++c.unknown_messages; });
        }
        // auth/subscribe from a server: meaningless, ignored.
      }
    } catch (const ProtocolError& e) {
      count([](ClientCounters& c) { ++c.protocol_errors; });
      why = fmt::format("protocol error: {}", e.what());
      spdlog::warn("publish client {}: {}", name, why);
      return hello;
    }
  }
  return hello;
}

void Subscriber::Impl::run() {
  const std::string name = options.endpoint.to_string();
  std::chrono::milliseconds backoff = options.reconnect_initial;
  while (!stopping.load()) {
    set_state(LinkState::connecting, {});
    std::string why;
    std::optional<Fd> fd = connect_once(why);
    if (stopping.load()) break;
    if (!fd) {
      count([](ClientCounters& c) { ++c.connect_failures; });
      spdlog::debug("publish client {}: {}; retrying in {} ms", name, why, backoff.count());
      set_state(LinkState::disconnected, why);
    } else {
      const bool had_hello = session(std::move(*fd), why);
      if (stopping.load()) break;
      if (had_hello) {
        count([](ClientCounters& c) { ++c.disconnects; });
        backoff = options.reconnect_initial;  // it worked: come back quickly after a restart
        spdlog::info("publish client {}: {}; reconnecting", name, why);
      } else {
        count([](ClientCounters& c) { ++c.connect_failures; });
      }
      set_state(LinkState::disconnected, why);
    }
    if (!wait(backoff)) break;
    backoff = std::min(backoff * 2, options.reconnect_max);
  }
  set_state(LinkState::stopped, {});
}

Subscriber::Subscriber(SubscriberOptions options) : impl_(std::make_unique<Impl>()) {
  if (options.reconnect_initial.count() <= 0 || options.reconnect_max < options.reconnect_initial ||
      options.connect_timeout.count() <= 0)
    throw std::invalid_argument("publish client: reconnect and connect times must be positive, max >= initial");
  impl_->options = std::move(options);
  impl_->thread = std::thread([m = impl_.get()] { m->run(); });
}

Subscriber::~Subscriber() { stop(); }

void Subscriber::stop() {
  if (impl_->stopping.exchange(true)) return;
  impl_->waker.wake();
  if (impl_->thread.joinable()) impl_->thread.join();
}

LinkState Subscriber::state() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->state;
}

std::string Subscriber::last_error() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->last_error;
}

ClientCounters Subscriber::counters() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->counters;
}

const Endpoint& Subscriber::endpoint() const { return impl_->options.endpoint; }

} // namespace ave::ingest::publish
