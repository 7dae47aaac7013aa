#pragma once
// The client of aved's published stream (docs/PUBLISH.md): connects to the daemon's local socket
// or a host:port, authenticates and subscribes, reads in a background thread and hands each
// parsed message to a callback; reconnects with exponential backoff when the daemon goes away.
#include "ingest/publish/protocol.hpp"

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::publish {

// Where a server is: a unix socket path, or an IP host and port.
struct Endpoint {
  enum class Kind { unix_socket, tcp } kind = Kind::unix_socket;
  std::string path;   // unix_socket
  std::string host;   // tcp: a name or an IPv4/IPv6 literal (without brackets)
  std::uint16_t port = 0;
  std::string to_string() const;  // "/run/aved.sock", "host:port", "[::1]:port"
};

// "unix:/path", a path (holds a '/'), "host:port" or "[v6]:port". Throws ave::base::core::InputError naming
// `text` when it is none of these (empty, no port, port outside 1..65535).
Endpoint parse_endpoint(const std::string& text);

enum class LinkState { connecting, connected, disconnected, stopped };

struct SubscriberOptions {
  Endpoint endpoint;
  std::string token;                                // sent as "auth" first when non-empty
  std::optional<std::vector<std::string>> devices;  // subscribe filter; absent: every device
  bool replay = true;                               // ask for the server's recent frames first
  bool stats = true;                                // ask for stats messages
  std::chrono::milliseconds reconnect_initial{100};  // first wait after a failed or lost connection
  std::chrono::milliseconds reconnect_max{5000};     // the backoff doubles up to this
  std::chrono::milliseconds connect_timeout{3000};
  // Called on the subscriber's thread, one at a time, in the order the messages came. A callback
  // that throws is logged and counted; the connection goes on. A slow callback slows the reading:
  // the server then drops this client's oldest messages (it never blocks the daemon).
  std::function<void(const Hello&)> on_hello;
  std::function<void(const PublishedFrame&)> on_frame;
  std::function<void(const Stats&)> on_stats;
  std::function<void(LinkState, const std::string& why)> on_state;
};

struct ClientCounters {
  std::uint64_t connects = 0;        // connections that got a hello
  std::uint64_t connect_failures = 0;
  std::uint64_t disconnects = 0;     // connections lost after a hello
  std::uint64_t frames = 0, stats = 0;
  std::uint64_t unknown_messages = 0;  // of types this version does not know (ignored)
  std::uint64_t protocol_errors = 0;   // connections dropped for a bad message from the server
  std::uint64_t auth_failures = 0;     // "error" with code "auth" from the server
  std::uint64_t callback_errors = 0;
};

class Subscriber {
public:
  // Starts the background thread, which connects at once. Throws std::invalid_argument when
  // the backoff times are not positive or reconnect_max < reconnect_initial.
  explicit Subscriber(SubscriberOptions options);
  ~Subscriber();  // stop()
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  // Closes the connection and joins the thread; no callback runs after it returns. Idempotent.
  // Not from inside a callback (it would wait for itself).
  void stop();
  LinkState state() const;
  std::string last_error() const;  // why the last connection failed or ended; empty: none yet
  ClientCounters counters() const;
  const Endpoint& endpoint() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::ingest::publish
