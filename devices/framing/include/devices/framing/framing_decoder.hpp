#pragma once
// The streaming decoder of AVE's framed device protocol (docs/PROTOCOL.md): bytes in, in any
// split, from any transport (a TCP socket, an Android Open Accessory bulk endpoint, a file);
// packets and device messages out. Corrupt, truncated or hostile input never throws: each
// rejected candidate packet is counted by reason and the decoder resynchronises by scanning for
// the next magic. A packet once accepted is never lost by later corruption.
//
// Memory: the byte buffer holds at most one partial packet plus one push chunk
// (<= max_packet_bytes + push_chunk_bytes); a header announcing a payload over the type's limit
// is rejected before anything is allocated for it. Decoded packets queue until popped: pop
// after every push (the TCP server does) to keep that queue to one read's worth.
#include "devices/framing/framing_protocol.hpp"

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ave::devices::framing {

struct DecoderCounters {
  std::uint64_t bytes_received = 0;
  std::uint64_t packets_accepted = 0;  // well-framed packets with valid content (heartbeats too)
  std::uint64_t messages_out = 0;      // DeviceMessages handed out by pop()
  std::uint64_t bytes_skipped = 0;     // discarded while looking for a packet start
  // Candidate packets rejected, by reason (one count per rejected candidate).
  std::uint64_t header_crc_errors = 0;
  std::uint64_t payload_crc_errors = 0;
  std::uint64_t bad_version = 0;
  std::uint64_t oversize_length = 0;   // payload_length above the type's limit
  std::uint64_t unknown_type = 0;      // well-framed, type not in this version (skipped whole)
  std::uint64_t bad_flags = 0;         // flag bits not defined for the type
  std::uint64_t truncated_payload = 0; // payload ends before its fields
  std::uint64_t trailing_bytes = 0;    // payload longer than its fields
  std::uint64_t bad_text = 0;          // string too long / not UTF-8, bad serial/kind/platform, config not a JSON object
  std::uint64_t bad_dimensions = 0;    // sample count, width/height or image size out of range
  std::uint64_t bad_image = 0;         // unknown encoding, or image lacks its encoding's signature
  std::uint64_t non_finite = 0;        // NaN/inf (IMU: per sample; others: per packet)
  std::uint64_t out_of_range = 0;      // a value outside its range (IMU: per sample)
  std::uint64_t unknown_sensor = 0;    // IMU sample with an unknown sensor type (that sample only)
  // Sequence numbers (per connection; a HELLO starts a new baseline).
  std::uint64_t sequence_gaps = 0;     // packets missing between accepted sequence numbers
  std::uint64_t sequence_resets = 0;   // backward jumps (the sender restarted its counter)

  // Every rejected candidate packet, whatever the reason (not the per-sample IMU counts).
  std::uint64_t rejected_packets() const {
    return header_crc_errors + payload_crc_errors + bad_version + oversize_length + unknown_type +
           bad_flags + truncated_payload + trailing_bytes + bad_text + bad_dimensions + bad_image;
  }
  bool operator==(const DecoderCounters&) const = default;
};

struct DecodedPacket {
  Packet packet;
  std::uint32_t sequence = 0;
  std::int64_t host_ns = 0;  // the host_ns of the push() that completed the packet
  std::string device;        // the device id in force when it was decoded
};

// A HELLO the decoder refused: what a host answers (HELLO_ACK status) and why.
struct RejectedHello {
  HelloStatus status = HelloStatus::malformed_hello;  // malformed_hello or unsupported_version
  std::string reason;                                 // "hello.config_json", "protocol version 2", ...
};

class StreamDecoder {
public:
  // `fallback_device_id` (e.g. "tcp:127.0.0.1:5555", "usb:1-2") names the device until a HELLO
  // gives a non-empty serial, so a stream that never says HELLO still yields messages.
  // `push_chunk_bytes` (>= 4096) is how much of a push is buffered at a time.
  explicit StreamDecoder(std::string fallback_device_id, std::size_t push_chunk_bytes = 64 * 1024);

  // Feeds bytes as they arrived; `host_ns` is the host CLOCK_MONOTONIC at their arrival and is
  // stamped on everything they complete. Never throws on bad input (std::bad_alloc aside).
  void push(std::span<const std::uint8_t> bytes, std::int64_t host_ns);

  // The next decoded packet (every type, including heartbeats, HELLO with its token, and
  // host->device messages), or nullopt. Use either this or pop(), not both.
  std::optional<DecodedPacket> pop_packet();
  // The next device message (append_device_messages of the decoded packets), or nullopt.
  std::optional<base::core::DeviceMessage> pop();

  // The next HELLO refused (malformed, or of another protocol version: a framed packet of type
  // HELLO whose header or payload version is not 1), or nullopt. A TCP host answers it with a
  // HELLO_ACK of that status and closes (PROTOCOL.md §3.6). At most 16 are kept.
  std::optional<RejectedHello> pop_rejected_hello();

  // The serial of the last HELLO, else the fallback id.
  const std::string& device_id() const { return device_id_; }
  const std::optional<Hello>& last_hello() const { return last_hello_; }
  const DecoderCounters& counters() const { return counters_; }
  // Bytes held for a packet not yet complete (0 when the stream ended at a packet boundary).
  std::size_t buffered_bytes() const { return buf_.size() - begin_; }
  std::size_t buffer_capacity() const { return buf_.capacity(); }
  std::size_t max_buffer_bytes() const { return max_packet_bytes + chunk_; }

private:
  void parse();
  void accept(std::size_t at, std::uint8_t type, std::uint16_t flags, std::uint32_t seq,
              std::size_t payload_len);
  void track_sequence(std::uint8_t type, std::uint32_t seq);
  void reject_hello(HelloStatus status, std::string reason);

  std::string fallback_;
  std::string device_id_;
  std::size_t chunk_;
  std::vector<std::uint8_t> buf_;
  std::size_t begin_ = 0;
  std::int64_t host_ns_ = 0;
  std::optional<std::uint32_t> expected_seq_;
  std::optional<Hello> last_hello_;
  std::deque<DecodedPacket> packets_;
  std::deque<RejectedHello> rejected_hellos_;
  std::vector<base::core::DeviceMessage> pending_;  // messages of one packet not yet popped, reversed
  DecoderCounters counters_;
};

} // namespace ave::devices::framing
