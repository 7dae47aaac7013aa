#pragma once
// The device side of AVE's framed protocol over TCP, for simulated phones, tests and benches:
// connect, send packets (numbered with the connection's running sequence), read what the host
// sends back (HELLO_ACK, STREAM_REQUEST, heartbeats). Blocking; one thread per client.
#include "devices/framing/framing_decoder.hpp"
#include "devices/framing/framing_protocol.hpp"

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

namespace ave::devices::framing {

class TcpDeviceClient {
public:
  // Connects to `host` (IPv4 dotted quad) : `port` within `timeout`. Throws ave::base::core::InputError
  // naming "tcp:<host>:<port>" when the address is bad or the connection fails.
  TcpDeviceClient(const std::string& host, std::uint16_t port,
                  std::chrono::milliseconds timeout = std::chrono::seconds(5));
  ~TcpDeviceClient();
  TcpDeviceClient(TcpDeviceClient&&) noexcept;
  TcpDeviceClient& operator=(TcpDeviceClient&&) noexcept;

  // Encodes and sends the whole packet (blocking). Throws std::invalid_argument for a packet
  // over a wire limit, ave::base::core::OutputError naming the server when the connection is gone.
  void send(const framing::Packet& packet);
  // Sends bytes as they are (tests: garbage, partial packets, hand-made corruption).
  void send_raw(std::span<const std::uint8_t> bytes);
  // The sequence number the next send() uses; set_next_sequence skips numbers (gap tests).
  std::uint32_t next_sequence() const;
  void set_next_sequence(std::uint32_t sequence);

  // The next packet from the host, or nullopt after `timeout` or once the host has closed
  // the connection (then host_closed() is true).
  std::optional<framing::Packet> receive(std::chrono::milliseconds timeout);
  bool host_closed() const;

  // Half-closes the sending side (the host sees an orderly end) / closes the socket.
  void shutdown_send();
  void close();

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::devices::framing
