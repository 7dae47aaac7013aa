#include "ingest/publish/publisher.hpp"

#include "ave/base/core/error.hpp"
#include "socket_util.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <deque>
#include <mutex>
#include <set>
#include <thread>

#include <poll.h>
#include <sys/stat.h>
#include <sys/un.h>

namespace ave::ingest::publish {
namespace {

using detail::Fd;
using Bytes = std::shared_ptr<const std::string>;

// One message waiting for a subscriber (shared: every subscriber queues the same encoded bytes).
struct Queued {
  Bytes bytes;
};

struct Client {
  std::uint64_t id = 0;
  Fd fd;
  std::string peer;
  bool awaiting_auth = false;
  std::int64_t auth_deadline_ns = 0;
  MessageReader reader{max_client_message_bytes};
  // The message being written and how much of it went out: I/O thread only. Kept out of the
  // queue so dropping the oldest queued message never cuts one in half on the wire.
  Bytes in_flight;
  std::size_t offset = 0;
  // Guarded by Impl::mutex (publish() runs on the pipeline thread).
  std::deque<Queued> queue;
  std::size_t queued_bytes = 0;
  bool subscribed = false;
  bool wants_stats = true;
  std::optional<std::set<std::string>> devices;
  std::uint64_t sent = 0, dropped = 0;

  bool takes(const std::string& device) const { return subscribed && (!devices || devices->count(device) != 0); }
};

struct ReplayEntry {
  std::string device;
  Bytes bytes;
};

} // namespace

struct Publisher::Impl {
  PublisherOptions options;
  bool tcp_needs_token = false;
  Fd unix_listener, tcp_listener;
  std::optional<std::uint16_t> tcp_port;
  dev_t socket_dev = 0;
  ino_t socket_ino = 0;
  detail::Waker waker;
  Bytes hello_bytes;

  mutable std::mutex mutex;  // clients' queues and filters, replay, counters
  std::vector<std::unique_ptr<Client>> clients;
  std::deque<ReplayEntry> replay;
  PublisherStats counters;  // .subscribers unused here
  std::uint64_t next_id = 1;

  std::atomic<bool> stopping{false};
  std::thread thread;

  void enqueue(Client& c, const Bytes& bytes) {
    c.queue.push_back(Queued{bytes});
    c.queued_bytes += bytes->size();
    // Oldest first: a viewer wants the newest poses. One message always fits (queue bytes >= max).
    while (c.queue.size() > options.subscriber_queue_messages || c.queued_bytes > options.subscriber_queue_bytes) {
      c.queued_bytes -= c.queue.front().bytes->size();
      c.queue.pop_front();
      ++c.dropped;
      ++counters.dropped_total;
    }
  }

  void run();
  void accept_all(int listener, bool is_tcp);
  // Returns false when the client is to be closed.
  bool read_from(Client& c);
  bool handle(Client& c, const std::string& payload);
  bool flush(Client& c);
  void close_with_error(Client& c, const std::string& code, const std::string& reason);
};

namespace {

std::string endpoint_name(const TcpListenOptions& t) { return fmt::format("publish.tcp {}:{}", t.bind_address, t.port); }

Fd listen_unix(const std::filesystem::path& path, unsigned mode, dev_t& dev, ino_t& ino) {
  const std::string name = "publish.unix_socket " + path.string();
  detail::SocketAddress address;
  try {
    address = detail::unix_address(path.string());
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError(name, e.what());
  }
  if (mode > 0777) throw base::core::InputError(name, fmt::format("mode {:o} is not a permission mode (0..0777)", mode));
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) throw base::core::InputError(name, "exists and is not a socket; refusing to replace it");
    // A socket file: a server still listening answers; one left by a crashed run refuses.
    const Fd probe(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (!probe.valid()) throw base::core::OutputError(name, "socket: " + detail::errno_text(errno));
    if (::connect(probe.get(), address.get(), address.length) == 0)
      throw base::core::InputError(name, "another server is listening on it");
    const int err = errno;
    if (err != ECONNREFUSED) throw base::core::OutputError(name, "cannot probe the existing socket: " + detail::errno_text(err));
    spdlog::warn("publish: replacing stale socket {}", path.string());
    if (::unlink(path.c_str()) != 0) throw base::core::OutputError(name, "cannot remove the stale socket: " + detail::errno_text(errno));
  }
  Fd fd(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (!fd.valid()) throw base::core::OutputError(name, "socket: " + detail::errno_text(errno));
  if (::bind(fd.get(), address.get(), address.length) != 0) throw base::core::OutputError(name, "bind: " + detail::errno_text(errno));
  // Until listen() nobody can connect, so the mode is in place before the first client.
  if (::chmod(path.c_str(), static_cast<mode_t>(mode)) != 0) {
    const int err = errno;
    ::unlink(path.c_str());
    throw base::core::OutputError(name, "chmod: " + detail::errno_text(err));
  }
  if (::listen(fd.get(), 64) != 0) {
    const int err = errno;
    ::unlink(path.c_str());
    throw base::core::OutputError(name, "listen: " + detail::errno_text(err));
  }
  if (::stat(path.c_str(), &st) == 0) {
    dev = st.st_dev;
    ino = st.st_ino;
  }
  detail::set_nonblocking(fd.get());
  return fd;
}

Fd listen_tcp(const TcpListenOptions& t, const detail::SocketAddress& address, std::uint16_t& port) {
  const std::string name = endpoint_name(t);
  Fd fd(::socket(address.family(), SOCK_STREAM | SOCK_CLOEXEC, 0));
  if (!fd.valid()) throw base::core::OutputError(name, "socket: " + detail::errno_text(errno));
  const int one = 1;
  ::setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd.get(), address.get(), address.length) != 0) throw base::core::OutputError(name, "bind: " + detail::errno_text(errno));
  if (::listen(fd.get(), 64) != 0) throw base::core::OutputError(name, "listen: " + detail::errno_text(errno));
  detail::SocketAddress bound;
  bound.length = sizeof bound.storage;
  // getsockname writes through the sockaddr* view of the storage.
  if (::getsockname(fd.get(), reinterpret_cast<sockaddr*>(&bound.storage), &bound.length) != 0)
    throw base::core::OutputError(name, "getsockname: " + detail::errno_text(errno));
  const std::string text = detail::peer_text(bound);
  port = static_cast<std::uint16_t>(std::stoul(text.substr(text.rfind(':') + 1)));
  detail::set_nonblocking(fd.get());
  return fd;
}

} // namespace

Publisher::Publisher(PublisherOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = std::move(options);
  PublisherOptions& o = m.options;
  if (o.unix_socket.empty() && !o.tcp) throw base::core::InputError("publish", "neither a unix socket nor a TCP listener is configured");
  if (o.subscriber_queue_messages < 1) throw base::core::InputError("publish.subscriber_queue_messages", "must be at least 1");
  if (o.subscriber_queue_bytes < max_message_bytes)
    throw base::core::InputError("publish.subscriber_queue_bytes", fmt::format("must be at least {} (one message)", max_message_bytes));
  if (o.replay_frames > 4096) throw base::core::InputError("publish.replay_frames", "must be at most 4096");
  if (o.max_subscribers < 1) throw base::core::InputError("publish.max_subscribers", "must be at least 1");
  if (o.max_unauthenticated < 1) throw base::core::InputError("publish.max_unauthenticated", "must be at least 1");
  if (o.handshake_timeout_ms <= 0) throw base::core::InputError("publish.handshake_timeout_ms", "must be positive");
  if (o.token.size() > max_string_bytes) throw base::core::InputError("publish.token", fmt::format("longer than {} bytes", max_string_bytes));
  o.hello.protocol_version = protocol_version;
  try {
    m.hello_bytes = std::make_shared<const std::string>(encode(o.hello));
  } catch (const ProtocolError& e) {
    throw base::core::InputError("publish.hello", e.what());
  }
  // Check TCP before creating the socket file, so a refused configuration leaves nothing behind.
  detail::SocketAddress tcp_address;
  if (o.tcp) {
    try {
      tcp_address = detail::ip_address(o.tcp->bind_address, o.tcp->port);
    } catch (const std::invalid_argument& e) {
      throw base::core::InputError(endpoint_name(*o.tcp), e.what());
    }
    if (!detail::is_loopback(tcp_address) && o.token.empty())
      throw base::core::InputError(endpoint_name(*o.tcp), "a TCP listener on a non-loopback address needs publish.token");
    m.tcp_needs_token = !o.token.empty();
  }
  if (!o.unix_socket.empty()) {
    m.unix_listener = listen_unix(o.unix_socket, o.unix_socket_mode, m.socket_dev, m.socket_ino);
    spdlog::info("publish: listening on {} (mode {:04o})", o.unix_socket.string(), o.unix_socket_mode);
  }
  if (o.tcp) {
    try {
      std::uint16_t port = 0;
      m.tcp_listener = listen_tcp(*o.tcp, tcp_address, port);
      m.tcp_port = port;
    } catch (...) {
      if (m.unix_listener.valid()) ::unlink(o.unix_socket.c_str());
      throw;
    }
    spdlog::info("publish: listening on TCP {}:{}{}", o.tcp->bind_address, *m.tcp_port,
                 m.tcp_needs_token ? " (token required)" : "");
  }
  m.thread = std::thread([&m] { m.run(); });
}

Publisher::~Publisher() { stop(); }

void Publisher::stop() {
  Impl& m = *impl_;
  if (m.stopping.exchange(true)) return;
  m.waker.wake();
  if (m.thread.joinable()) m.thread.join();
  {
    std::lock_guard lock(m.mutex);
    m.clients.clear();
  }
  m.tcp_listener.reset();
  if (m.unix_listener.valid()) {
    m.unix_listener.reset();
    // Only our own socket: a later daemon may already have replaced the file.
    struct stat st {};
    if (::lstat(m.options.unix_socket.c_str(), &st) == 0 && st.st_dev == m.socket_dev && st.st_ino == m.socket_ino)
      ::unlink(m.options.unix_socket.c_str());
  }
  std::lock_guard lock(m.mutex);
  spdlog::info("publish: stopped ({} frames published, {} messages dropped for slow subscribers)",
               m.counters.frames_published, m.counters.dropped_total);
}

bool Publisher::publish(const PublishedFrame& frame) {
  Impl& m = *impl_;
  if (m.stopping.load()) return false;
  Bytes bytes;
  std::optional<std::string> problem = frame_problem(frame);
  if (!problem) {
    try {
      bytes = std::make_shared<const std::string>(encode(frame));
    } catch (const ProtocolError& e) {
      problem = e.what();
    }
  }
  std::lock_guard lock(m.mutex);
  if (problem) {
    const std::uint64_t n = ++m.counters.frames_rejected;
    if (n == 1 || n % 1000 == 0)
      spdlog::warn("publish: frame {} of device '{}' not published: {} ({} refused so far)", frame.frame_id,
                   frame.device, *problem, n);
    return false;
  }
  ++m.counters.frames_published;
  if (m.options.replay_frames > 0) {
    m.replay.push_back(ReplayEntry{frame.device, bytes});
    if (m.replay.size() > m.options.replay_frames) m.replay.pop_front();
  }
  bool any = false;
  for (auto& c : m.clients)
    if (c->takes(frame.device)) {
      m.enqueue(*c, bytes);
      any = true;
    }
  if (any) m.waker.wake();
  return true;
}

void Publisher::publish_stats(const std::vector<DeviceCounters>& devices) {
  Impl& m = *impl_;
  if (m.stopping.load()) return;
  Stats s;
  s.host_ns = detail::monotonic_ns();
  s.devices = devices;
  if (s.devices.size() > max_stats_entries) s.devices.resize(max_stats_entries);
  {
    std::lock_guard lock(m.mutex);
    for (const auto& c : m.clients)
      if (s.subscribers.size() < max_stats_entries)
        s.subscribers.push_back(SubscriberCounters{c->id, c->peer, c->sent, c->dropped, c->queue.size()});
    s.frames_published = m.counters.frames_published;
    s.dropped_total = m.counters.dropped_total;
  }
  Bytes bytes;
  try {
    bytes = std::make_shared<const std::string>(encode(s));
  } catch (const ProtocolError& e) {
    spdlog::warn("publish: stats not published: {}", e.what());
    return;
  }
  std::lock_guard lock(m.mutex);
  ++m.counters.stats_published;
  bool any = false;
  for (auto& c : m.clients)
    if (c->subscribed && c->wants_stats) {
      m.enqueue(*c, bytes);
      any = true;
    }
  if (any) m.waker.wake();
}

PublisherStats Publisher::stats() const {
  const Impl& m = *impl_;
  std::lock_guard lock(m.mutex);
  PublisherStats s = m.counters;
  for (const auto& c : m.clients) {
    s.subscribers.push_back(SubscriberCounters{c->id, c->peer, c->sent, c->dropped, c->queue.size()});
    s.subscribed += c->subscribed ? 1 : 0;
  }
  return s;
}

std::optional<std::uint16_t> Publisher::tcp_port() const { return impl_->tcp_port; }
const std::filesystem::path& Publisher::unix_socket() const { return impl_->options.unix_socket; }

// ---- the I/O thread ---------------------------------------------------------------------------

void Publisher::Impl::accept_all(int listener, bool is_tcp) {
  for (;;) {
    detail::SocketAddress peer;
    peer.length = sizeof peer.storage;
    Fd fd(::accept4(listener, reinterpret_cast<sockaddr*>(&peer.storage), &peer.length, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (!fd.valid()) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNABORTED)
        spdlog::warn("publish: accept: {}", detail::errno_text(errno));
      return;
    }
    auto c = std::make_unique<Client>();
    c->fd = std::move(fd);
    c->peer = is_tcp ? detail::peer_text(peer) : "unix";
    std::lock_guard lock(mutex);
    const bool must_auth = is_tcp && tcp_needs_token;
    const auto waiting = static_cast<std::size_t>(
        std::count_if(clients.begin(), clients.end(), [](const std::unique_ptr<Client>& k) { return k->awaiting_auth; }));
    const std::size_t subscribers = clients.size() - waiting;
    if (must_auth ? waiting >= options.max_unauthenticated : subscribers >= options.max_subscribers) {
      ++counters.connections_refused_full;
      spdlog::warn("publish: refusing {}: {}", c->peer,
                   must_auth ? fmt::format("{} connections waiting to authenticate already", waiting)
                             : fmt::format("{} subscribers already", subscribers));
      close_with_error(*c, "full", must_auth ? fmt::format("{} connections are waiting to authenticate", waiting)
                                             : fmt::format("the server has its {} subscribers", options.max_subscribers));
      continue;
    }
    c->id = next_id++;
    ++counters.connections_accepted;
    if (is_tcp && tcp_needs_token) {
      c->awaiting_auth = true;
      c->auth_deadline_ns = detail::monotonic_ns() + std::int64_t{options.handshake_timeout_ms} * 1'000'000;
    } else {
      c->in_flight = hello_bytes;
    }
    spdlog::info("publish: subscriber {} connected ({})", c->id, c->peer);
    clients.push_back(std::move(c));
  }
}

void Publisher::Impl::close_with_error(Client& c, const std::string& code, const std::string& reason) {
  // Best effort, one non-blocking send, and only between messages (never inside a half-written one).
  if (c.fd.valid() && (!c.in_flight || c.offset == 0)) {
    try {
      const std::string bytes = encode(ErrorMessage{code, reason});
      [[maybe_unused]] const auto n = ::send(c.fd.get(), bytes.data(), bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    } catch (const ProtocolError&) {
    }
  }
  c.fd.reset();
}

bool Publisher::Impl::handle(Client& c, const std::string& payload) {
  Message msg = decode_message(payload);  // ProtocolError: the caller closes
  if (c.awaiting_auth) {
    const auto* auth = std::get_if<Auth>(&msg);
    if (auth == nullptr || !constant_time_equal(auth->token, options.token)) {
      std::lock_guard lock(mutex);
      ++counters.auth_failures;
      spdlog::warn("publish: subscriber {} ({}): {}", c.id, c.peer, auth == nullptr ? "did not authenticate first" : "wrong token");
      close_with_error(c, "auth", auth == nullptr ? "authenticate first" : "wrong token");
      return false;
    }
    std::lock_guard lock(mutex);
    const auto subscribers = static_cast<std::size_t>(
        std::count_if(clients.begin(), clients.end(), [](const std::unique_ptr<Client>& k) { return !k->awaiting_auth; }));
    if (subscribers >= options.max_subscribers) {
      ++counters.connections_refused_full;
      spdlog::warn("publish: subscriber {} ({}) authenticated, but {} subscribers are connected already", c.id, c.peer, subscribers);
      close_with_error(c, "full", fmt::format("the server has its {} subscribers", options.max_subscribers));
      return false;
    }
    c.awaiting_auth = false;
    c.in_flight = hello_bytes;
    c.offset = 0;
    return true;
  }
  if (auto* sub = std::get_if<Subscribe>(&msg)) {
    std::lock_guard lock(mutex);
    if (sub->devices) c.devices = std::set<std::string>(sub->devices->begin(), sub->devices->end());
    else c.devices.reset();
    c.wants_stats = sub->stats;
    const bool first = !c.subscribed;
    c.subscribed = true;
    if (first && sub->replay)
      for (const ReplayEntry& r : replay)
        if (c.takes(r.device)) enqueue(c, r.bytes);
    spdlog::info("publish: subscriber {} ({}) subscribed to {}", c.id, c.peer,
                 c.devices ? fmt::format("{} devices", c.devices->size()) : std::string("all devices"));
    return true;
  }
  // auth on a connection that needs none, and anything newer or server-only: ignored.
  return true;
}

bool Publisher::Impl::read_from(Client& c) {
  char buf[16 * 1024];
  // A bounded amount per wake-up so one chatty client cannot starve the others.
  for (int round = 0; round < 16; ++round) {
    const ssize_t n = ::recv(c.fd.get(), buf, sizeof buf, 0);
    if (n == 0) {
      if (c.reader.buffered() > 0) {
        std::lock_guard lock(mutex);
        ++counters.protocol_errors;
        spdlog::warn("publish: subscriber {} ({}) closed inside a message ({} bytes of it)", c.id, c.peer,
                     c.reader.buffered());
      }
      return false;
    }
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
    try {
      c.reader.feed(buf, static_cast<std::size_t>(n));
      while (auto payload = c.reader.next())
        if (!handle(c, *payload)) return false;
    } catch (const ProtocolError& e) {
      std::lock_guard lock(mutex);
      ++counters.protocol_errors;
      spdlog::warn("publish: subscriber {} ({}): {}; closing", c.id, c.peer, e.what());
      close_with_error(c, "protocol", e.what());
      return false;
    }
  }
  return true;
}

bool Publisher::Impl::flush(Client& c) {
  // At most this many messages per wake-up, so a fast reader of a busy stream cannot starve the rest.
  for (int round = 0; round < 256; ++round) {
    if (!c.in_flight) {
      std::lock_guard lock(mutex);
      if (c.queue.empty()) return true;
      c.in_flight = std::move(c.queue.front().bytes);
      c.queued_bytes -= c.in_flight->size();
      c.queue.pop_front();
      c.offset = 0;
    }
    const std::string& b = *c.in_flight;
    const ssize_t n = ::send(c.fd.get(), b.data() + c.offset, b.size() - c.offset, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return true;
      spdlog::info("publish: subscriber {} ({}): {}", c.id, c.peer, detail::errno_text(errno));
      return false;
    }
    c.offset += static_cast<std::size_t>(n);
    if (c.offset == b.size()) {
      c.in_flight.reset();
      c.offset = 0;
      std::lock_guard lock(mutex);
      ++c.sent;
    }
  }
  return true;
}

void Publisher::Impl::run() {
  std::vector<pollfd> fds;
  std::vector<Client*> polled;
  while (!stopping.load()) {
    fds.clear();
    polled.clear();
    fds.push_back(pollfd{waker.fd(), POLLIN, 0});
    const std::size_t first_listener = fds.size();
    if (unix_listener.valid()) fds.push_back(pollfd{unix_listener.get(), POLLIN, 0});
    if (tcp_listener.valid()) fds.push_back(pollfd{tcp_listener.get(), POLLIN, 0});
    const std::size_t first_client = fds.size();
    std::int64_t next_deadline = -1;
    {
      std::lock_guard lock(mutex);
      for (auto& c : clients) {
        short events = POLLIN;
        if (c->in_flight || !c->queue.empty()) events = static_cast<short>(events | POLLOUT);
        fds.push_back(pollfd{c->fd.get(), events, 0});
        polled.push_back(c.get());
        if (c->awaiting_auth && (next_deadline < 0 || c->auth_deadline_ns < next_deadline))
          next_deadline = c->auth_deadline_ns;
      }
    }
    int timeout_ms = -1;
    if (next_deadline >= 0)
      timeout_ms = static_cast<int>(std::clamp<std::int64_t>((next_deadline - detail::monotonic_ns()) / 1'000'000 + 1, 0, 60'000));
    const int ready = ::poll(fds.data(), static_cast<nfds_t>(fds.size()), timeout_ms);
    if (ready < 0) {
      if (errno == EINTR) continue;
      spdlog::error("publish: poll: {}", detail::errno_text(errno));
      break;
    }
    if ((fds[0].revents & POLLIN) != 0) waker.drain();
    for (std::size_t i = first_listener; i < first_client; ++i)
      if ((fds[i].revents & POLLIN) != 0) accept_all(fds[i].fd, fds[i].fd == tcp_listener.get());
    const std::int64_t now = detail::monotonic_ns();
    for (std::size_t i = 0; i < polled.size(); ++i) {
      Client& c = *polled[i];
      const short re = fds[first_client + i].revents;
      bool keep = c.fd.valid();
      if (keep && (re & POLLIN) != 0) keep = read_from(c);
      if (keep && (re & (POLLERR | POLLNVAL)) != 0) keep = false;
      if (keep && (re & POLLHUP) != 0 && (re & POLLIN) == 0) keep = false;
      // Queued data is written as soon as possible, not only after POLLOUT: most sends succeed.
      if (keep && !c.awaiting_auth) keep = flush(c);
      if (keep && c.awaiting_auth && now >= c.auth_deadline_ns) {
        std::lock_guard lock(mutex);
        ++counters.auth_failures;
        spdlog::warn("publish: subscriber {} ({}) did not authenticate within {} ms", c.id, c.peer,
                     options.handshake_timeout_ms);
        close_with_error(c, "auth", "no auth within the timeout");
        keep = false;
      }
      if (!keep) c.fd.reset();
    }
    std::lock_guard lock(mutex);
    const auto gone = std::remove_if(clients.begin(), clients.end(), [&](const std::unique_ptr<Client>& c) {
      if (c->fd.valid()) return false;
      spdlog::info("publish: subscriber {} ({}) disconnected ({} sent, {} dropped)", c->id, c->peer, c->sent, c->dropped);
      return true;
    });
    clients.erase(gone, clients.end());
  }
}

} // namespace ave::ingest::publish
