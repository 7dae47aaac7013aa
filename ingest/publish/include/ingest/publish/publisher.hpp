#pragma once
// The daemon's side of the published stream (docs/PUBLISH.md): a server on a local socket
// (AF_UNIX, stream) and optionally TCP, one I/O thread, many subscribers. The pipeline thread
// calls publish() and publish_stats(); they never wait for a subscriber: each subscriber has a
// bounded queue (messages and bytes) and one that reads too slowly loses its oldest queued
// messages, counted in its counters and in the stats it receives.
#include "ingest/publish/protocol.hpp"

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::publish {

struct TcpListenOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal ("0.0.0.0", "::" for all)
  std::uint16_t port = 0;                  // 0: an ephemeral port (Publisher::tcp_port says which)
};

struct PublisherOptions {
  // AF_UNIX stream socket; empty: none. A stale socket file (nothing listening) is replaced; a
  // path that exists and is not a socket, or where a server answers, is refused.
  std::filesystem::path unix_socket;
  unsigned unix_socket_mode = 0660;  // permission bits of the socket file, applied before listen()
  std::optional<TcpListenOptions> tcp;
  // Shared secret a TCP client must send first ("auth"); empty: no auth. Required when the TCP
  // bind address is not a loopback address. Not asked on the local socket (its mode guards it).
  std::string token;
  std::size_t subscriber_queue_messages = 512;         // per subscriber, >= 1
  std::size_t subscriber_queue_bytes = 8 * 1024 * 1024;  // per subscriber, >= max_message_bytes
  std::size_t replay_frames = 0;   // the last K frames a new subscriber gets first (0: none), <= 4096
  // Subscribers (local, or TCP once authenticated) at once; one beyond is told "full" and closed,
  // >= 1. A TCP connection still owing its "auth" does not count: it holds one of
  // max_unauthenticated places instead, so strangers on the network cannot lock out local viewers.
  std::size_t max_subscribers = 64;
  std::size_t max_unauthenticated = 16;  // TCP connections waiting to authenticate, >= 1
  int handshake_timeout_ms = 10000;  // a TCP client with a token must auth within this, > 0
  Hello hello;  // what every subscriber gets first (protocol_version is set by the publisher)
};

// Server-side counters (Publisher::stats()). Counters only grow.
struct PublisherStats {
  std::uint64_t frames_published = 0;  // publish() calls whose frame was sent to the subscribers
  std::uint64_t frames_rejected = 0;   // publish() calls refused (frame_problem, or not encodable)
  std::uint64_t stats_published = 0;
  std::uint64_t connections_accepted = 0;
  std::uint64_t connections_refused_full = 0;
  std::uint64_t auth_failures = 0;     // wrong or missing token, or no auth within the timeout
  std::uint64_t protocol_errors = 0;   // connections closed for a bad length, bad JSON, a bad or truncated message
  std::uint64_t dropped_total = 0;     // messages dropped from slow subscribers' queues, gone ones included
  std::vector<SubscriberCounters> subscribers;  // connected now, by id
  std::size_t subscribed = 0;  // of those, the ones that sent "subscribe" (they get frames)
};

class Publisher {
public:
  // Binds and listens on what `options` names and starts the I/O thread. Throws ave::base::core::InputError
  // naming the option ("publish.unix_socket <path>", "publish.tcp <addr>:<port>", "publish.token",
  // ...) when it is invalid (a non-loopback TCP bind without a token, a path that is not a
  // socket, a path too long for sockaddr_un, an address that does not parse, no listener at all)
  // and ave::base::core::OutputError naming the socket when bind/listen fails (address in use, permission).
  explicit Publisher(PublisherOptions options);
  ~Publisher();  // stop()
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // Any thread; never blocks on I/O (it takes a mutex held only for queue operations). Sends the
  // frame to every subscriber whose filter takes its device and keeps it in the replay buffer.
  // Returns false, counting frames_rejected and logging (rate-limited), when frame_problem()
  // finds fault with it or it cannot be encoded.
  bool publish(const PublishedFrame& frame);
  // Any thread; never blocks. Sends a "stats" message with these device counters and the
  // server's own (subscribers, drops) to every subscriber that asked for stats.
  void publish_stats(const std::vector<DeviceCounters>& devices);

  PublisherStats stats() const;
  // The bound TCP port (useful with port 0); nullopt without TCP.
  std::optional<std::uint16_t> tcp_port() const;
  const std::filesystem::path& unix_socket() const;

  // Closes every connection and listener, joins the I/O thread and removes the socket file (when
  // it is still the one this publisher made). Idempotent; publish() after stop() is a no-op
  // returning false.
  void stop();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::ingest::publish
