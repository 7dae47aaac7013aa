#pragma once
// The wire protocol of aved's published stream (docs/PUBLISH.md, protocol version 1): messages,
// each a u32 little-endian payload length followed by that many bytes of UTF-8 JSON with a
// "type" member. This header is the codec only (no sockets): encode_* build whole wire messages,
// decode_message parses one payload, MessageReader splits a byte stream into payloads with the
// length checked BEFORE anything is allocated.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace ave::ingest::publish {

inline constexpr int protocol_version = 1;
inline constexpr std::size_t header_bytes = 4;
// The largest payload either side sends or accepts (a posed frame is ~1.5 KiB; stats with many
// devices and subscribers stay far below).
inline constexpr std::size_t max_message_bytes = 1024 * 1024;
// What a server accepts from a client (auth and subscribe are small).
inline constexpr std::size_t max_client_message_bytes = 64 * 1024;
// Bounds on the contents a decoder accepts, checked before the values are copied.
inline constexpr std::size_t max_string_bytes = 4096;  // paths, device ids, versions, tokens
inline constexpr std::size_t max_filter_devices = 1024;
inline constexpr std::size_t max_stats_entries = 4096;  // devices or subscribers in one stats message

// A message that breaks the protocol (bad length, not JSON, a member missing or of the wrong type
// or out of range). The connection it came on is closed.
class ProtocolError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// The world whose frame W every published pose is in (CONVENTIONS.md: ENU at the anchor, UTM zone
// fixed by the anchor).
struct WorldInfo {
  std::string name;
  double anchor_lat_deg = 0, anchor_lon_deg = 0;  // WGS84
  double anchor_h_msl_m = 0;                      // orthometric height of W's origin (EGM96)
  int utm_zone = 0;                               // 1..60; 0 for UPS
  bool northern = true;
};

// Server -> client, first message of every connection (after a successful auth on TCP).
struct Hello {
  int protocol_version = ingest::publish::protocol_version;
  std::string daemon_version;       // e.g. "0.1.0"
  std::optional<WorldInfo> world;   // absent: the daemon poses in no world (frames are not published then)
  std::string store_path;           // the daemon's database, absolute
};

// One camera frame with its pose T_W_C, as stored in the daemon's store.
struct PublishedFrame {
  std::int64_t frame_id = 0;    // the store's frame id (frames.id), > 0
  std::int64_t session_id = 0;  // the store's session id
  std::string device;           // the device's identity (DeviceMessage::device), non-empty
  // Clocks (CONVENTIONS.md): host CLOCK_MONOTONIC at the exposure's arrival, the device's own
  // clock, and UTC when the daemon's clock model knows it.
  std::int64_t host_ns = 0;
  std::optional<std::int64_t> device_ns;
  std::optional<std::int64_t> utc_ns;
  // The store's image file: absolute path, content hash (lower-case hex), size as stored.
  std::string image_path;
  std::string image_sha256;
  int width_px = 0, height_px = 0;  // 1..16384
  std::string encoding = "jpeg";    // "jpeg" or "png"
  // Pinhole intrinsics in pixels of the image as stored, OpenSfM/Brown k1, k2 (0: none).
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0, k1 = 0, k2 = 0;
  // T_W_C: camera centre in W (m) and q_W_C Hamilton (w, x, y, z), unit.
  std::array<double, 3> p_W_m{0, 0, 0};
  std::array<double, 4> q_W_C{1, 0, 0, 0};
  // 6x6 row-major on the tangent space [δθ_C rad, δp_W m]; absent: unknown.
  std::optional<std::array<double, 36>> covariance;
  std::string pose_source = "ekf";  // "ekf", "manual", "exif", "synthetic", "reconstruction"
  bool pose_partial = false;        // only part of the pose is known (e.g. EXIF without tilt)
};

// Counters one device's frames went through in the pipeline (its queue, fusion, store).
struct DeviceCounters {
  std::string device;
  std::uint64_t received = 0, accepted = 0, dropped = 0;
};

// One subscriber as the server sees it.
struct SubscriberCounters {
  std::uint64_t id = 0;        // per server, from 1, never reused
  std::string peer;            // "unix" or "ip:port"
  std::uint64_t sent = 0;      // messages written whole
  std::uint64_t dropped = 0;   // messages dropped from its queue because it read too slowly
  std::uint64_t queued = 0;    // messages waiting now
};

// Server -> client: counters, sent when the pipeline calls Publisher::publish_stats.
struct Stats {
  std::int64_t host_ns = 0;  // CLOCK_MONOTONIC when made
  std::vector<DeviceCounters> devices;
  std::vector<SubscriberCounters> subscribers;
  std::uint64_t frames_published = 0;
  std::uint64_t dropped_total = 0;  // over all subscribers, gone ones included
};

// Server -> client before the server closes a connection for a reason the client should know
// ("auth", "full", "protocol").
struct ErrorMessage {
  std::string code;
  std::string reason;
};

// Client -> server: the shared token, first message on a TCP listener with a token.
struct Auth {
  std::string token;
};

// Client -> server: start (or change) the stream of frames and stats.
struct Subscribe {
  std::optional<std::vector<std::string>> devices;  // absent: every device
  bool replay = true;                               // first the server's buffered recent frames
  bool stats = true;                                // also the stats messages
};

// A message of a type this version does not know ("detection" and "track" are reserved):
// ignored by the receiver, so newer servers and clients can add messages.
struct UnknownMessage {
  std::string type;
};

using Message = std::variant<Hello, PublishedFrame, Stats, ErrorMessage, Auth, Subscribe, UnknownMessage>;

// The wire bytes of one message: 4-byte little-endian length, then the JSON. Doubles are written
// so that they parse back bit-exactly. Throws ProtocolError when a value cannot be sent (a
// non-finite number, a string over max_string_bytes, a payload over max_message_bytes).
std::string encode(const Message& message);

// Parses one payload (the JSON after the length). Throws ProtocolError naming what is wrong.
// Members this version does not know are ignored; a missing "type" or a known type with a missing
// or ill-typed member is an error.
Message decode_message(std::string_view payload);

// Splits a byte stream into payloads. Feed it what recv() returned, then take payloads until
// next() returns nullopt. A length of 0 or above `max_payload_bytes` throws ProtocolError as soon
// as its 4 header bytes are in, before any payload byte is buffered.
class MessageReader {
public:
  explicit MessageReader(std::size_t max_payload_bytes = max_message_bytes);
  void feed(const char* data, std::size_t size);
  std::optional<std::string> next();
  // Bytes of an incomplete message held (for "truncated at end of stream" diagnostics).
  std::size_t buffered() const { return buffer_.size() - start_; }

private:
  std::size_t max_payload_;
  std::string buffer_;
  std::size_t start_ = 0;
};

// What makes `frame` unusable by a viewer (frame_id <= 0, empty device, a relative or empty image
// path, a size outside 1..16384, non-positive or non-finite focal lengths, a quaternion whose norm
// is not 1 within 1e-6, a non-finite number); nullopt when it is fine. The publisher refuses such
// frames and LiveFrameSource drops them, both counted.
std::optional<std::string> frame_problem(const PublishedFrame& frame);

// Equal in time independent of where `given` differs from `expected` (for the token).
bool constant_time_equal(std::string_view given, std::string_view expected);

// The type name of a message as on the wire ("hello", "posed_frame", ...).
const char* type_name(const Message& message);

} // namespace ave::ingest::publish
