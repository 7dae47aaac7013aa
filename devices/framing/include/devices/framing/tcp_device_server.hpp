#pragma once
// Phones and rigs speaking AVE's framed protocol (docs/PROTOCOL.md) over TCP: Wi-Fi, USB
// tethering, or `adb forward`/`adb reverse`. One I/O thread polls the listening socket and every
// connection, decodes what arrives and hands each device message to the caller's callback.
//
// Flow control: the message callback runs on the I/O thread. While it blocks (a full pipeline
// queue), the server reads nothing from any connection, the kernel's socket buffers fill and TCP
// makes the phones wait: a blocking callback is the intended backpressure. Timeouts are checked
// only after the pending reads, so time spent in the callback never closes a connection.
//
// Security and bounds: with a bind address other than loopback a token is mandatory (the
// constructor refuses otherwise); the HELLO must carry it (compared in constant time). Every
// connection must open with an accepted HELLO within hello_timeout, else it is closed; a packet
// before it closes the connection and nothing of it is delivered. A malformed HELLO, or one of
// another protocol version, is answered with HELLO_ACK status 4 or 2 and closed; a connection
// over max_connections, or a device the admit callback refuses, with status 3. A connection that
// sends nothing but heartbeats for data_timeout is closed: a slot is for a device that streams.
#include "ave/base/core/device_messages.hpp"
#include "devices/framing/framing_decoder.hpp"

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace ave::devices::framing {

struct TcpDeviceServerOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal; "0.0.0.0" / "::" = every interface
  std::uint16_t port = 0;                  // 0 = an ephemeral port (see TcpDeviceServer::port())
  std::string required_token;              // empty = none; mandatory unless bind_address is loopback
  // A connection must deliver an accepted HELLO within this.
  std::chrono::milliseconds hello_timeout{5000};
  // A connection whose last packet other than a heartbeat is older than this is closed.
  std::chrono::milliseconds data_timeout{60000};
  // A connection with no complete packet for this long is closed: idle (phones send a
  // heartbeat at least every 2 s) or stuck in a partial packet (slowloris).
  std::chrono::milliseconds idle_timeout{15000};
  // A connection that sends this many bytes that are not a valid packet since its last valid
  // one is closed (a peer flooding garbage).
  std::size_t max_garbage_bytes = 1 << 20;
  std::size_t max_connections = 16;  // further connections are accepted and closed at once
  std::size_t read_buffer_bytes = 64 * 1024;  // one read() per connection per poll round, >= 4096
};

enum class DisconnectReason {
  peer_closed,        // orderly close by the peer
  peer_closed_mid_packet,  // closed with part of a packet unread
  read_error,         // reset or other socket error
  bad_token,          // HELLO with a missing or wrong token
  hello_timeout,      // no accepted HELLO within hello_timeout
  not_authenticated,  // a packet other than HELLO before the accepted HELLO
  malformed_hello,    // a HELLO that breaks the protocol's rules (HELLO_ACK status 4)
  unsupported_version,  // a HELLO of another protocol version (HELLO_ACK status 2)
  refused_device,     // the admit callback had no room for the device (HELLO_ACK status 3)
  no_data,            // nothing but heartbeats for data_timeout
  idle_timeout,       // no complete packet within idle_timeout
  garbage,            // more than max_garbage_bytes of invalid bytes
  replaced,           // the same device (serial) connected again; the old connection is dropped
  server_full,        // max_connections reached
  server_stopped,
};
const char* to_string(DisconnectReason reason);

// Per-connection figures, kept after the connection closes in its disconnect event.
struct ConnectionStats {
  std::string device;  // HELLO's serial, else "tcp:<peer address>:<peer port>"
  std::string peer;    // "<address>:<port>"
  bool authenticated = false;
  std::uint64_t messages_delivered = 0;
  framing::DecoderCounters decoder;
};

struct ConnectionEvent {
  enum class Kind { connected, hello, disconnected };
  Kind kind = Kind::connected;
  ConnectionStats stats;  // device is the fallback id until the HELLO names one
  DisconnectReason reason = DisconnectReason::peer_closed;  // for disconnected only
};

struct TcpDeviceServerCounters {
  std::uint64_t connections_accepted = 0;
  std::uint64_t connections_refused = 0;  // over max_connections
  std::uint64_t auth_failures = 0;        // bad_token, hello_timeout, not_authenticated
  std::uint64_t hellos_rejected = 0;      // malformed_hello, unsupported_version, refused_device
  std::uint64_t messages_delivered = 0;
  std::uint64_t packets_rejected = 0;     // DecoderCounters::rejected_packets over all connections
};

class TcpDeviceServer {
public:
  using MessageCallback = std::function<void(base::core::DeviceMessage&&)>;
  using EventCallback = std::function<void(const ConnectionEvent&)>;
  // Asked at each accepted HELLO whether the device (its id) may stream; false answers HELLO_ACK
  // status 3 and closes. The device is told it has a slot only after this said yes.
  using AdmitCallback = std::function<bool(const std::string& device)>;

  // Binds, listens and starts the I/O thread. The callbacks run on that thread, never
  // concurrently with each other; `on_event` and `admit` may be empty (every device admitted).
  // Throws std::invalid_argument for bad options (a non-loopback bind without a token, an
  // unparsable address) and ave::base::core::OutputError naming the address when the socket
  // cannot be bound.
  TcpDeviceServer(TcpDeviceServerOptions options, MessageCallback on_message, EventCallback on_event = {},
                  AdmitCallback admit = {});
  ~TcpDeviceServer();  // stop()
  TcpDeviceServer(const TcpDeviceServer&) = delete;
  TcpDeviceServer& operator=(const TcpDeviceServer&) = delete;

  std::uint16_t port() const { return port_; }  // the bound port
  // Closes every connection (each gets a server_stopped event) and joins the I/O thread.
  // Idempotent; must not be called from inside a callback.
  void stop();

  // Queues a host->device packet (StreamRequest, Heartbeat) for every open connection whose
  // device id is `device`; returns how many it was queued for. Thread-safe.
  std::size_t send_to(const std::string& device, const framing::Packet& packet);

  TcpDeviceServerCounters counters() const;
  std::vector<ConnectionStats> connections() const;  // the open connections now

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

} // namespace ave::devices::framing
