#pragma once
// AVE's framed device protocol, version 1 (docs/PROTOCOL.md is the normative text; this header
// mirrors it): the packet layout, the message structs, CRC-32C, and the encoder that turns a
// message into the bytes a phone sends. The streaming decoder is framing_decoder.hpp; the TCP
// transport is tcp_device_server.hpp / tcp_device_client.hpp.
//
// Every multi-byte field is little-endian. A packet is
//   header (20 bytes) | payload (payload_length bytes) | payload CRC (4 bytes)
// and the header is
//   magic "AVEP" (41 56 45 50) | version u8 | type u8 | flags u16 | sequence u32 |
//   payload_length u32 | header_crc u32 (CRC-32C of header bytes 0..15)
// and the trailing CRC is the CRC-32C of every byte before it (header incl. header_crc, payload).
#include "ave/base/core/device_messages.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

namespace ave::devices::framing {

inline constexpr std::array<std::uint8_t, 4> packet_magic{0x41, 0x56, 0x45, 0x50};  // "AVEP"
inline constexpr std::uint8_t protocol_version = 1;
inline constexpr std::size_t header_bytes = 20;
inline constexpr std::size_t trailer_bytes = 4;
inline constexpr std::size_t packet_overhead_bytes = header_bytes + trailer_bytes;

// Limits a receiver checks before allocating (a device is untrusted input).
inline constexpr std::size_t max_imu_batch_samples = 2048;
inline constexpr std::size_t max_token_bytes = 256;
inline constexpr std::size_t max_message_text_bytes = base::core::max_device_text_bytes;
inline constexpr std::size_t camera_frame_fixed_bytes = 72;  // camera payload before the image
inline constexpr std::size_t max_payload_bytes = camera_frame_fixed_bytes + base::core::max_frame_bytes;
inline constexpr std::size_t max_packet_bytes = packet_overhead_bytes + max_payload_bytes;

// Physical sanity bounds on IMU values (far above any phone's saturation; a value beyond is
// corruption or a unit mistake, e.g. deg/s sent as rad/s is still inside, mG as µT is not).
inline constexpr double max_abs_gyro_rad_s = 1000.0;
inline constexpr double max_abs_accel_m_s2 = 2000.0;
inline constexpr double max_abs_mag_uT = 10000.0;

enum class MessageType : std::uint8_t {
  hello = 0x01,         // device -> host
  imu_batch = 0x02,     // device -> host
  gnss_fix = 0x03,      // device -> host
  camera_frame = 0x04,  // device -> host
  heartbeat = 0x05,     // both directions
  hello_ack = 0x81,     // host -> device
  stream_request = 0x82 // host -> device
};

// Header flag bits. Bits not defined for a message type must be zero; a receiver rejects the
// packet otherwise (counted as bad_flags).
inline constexpr std::uint16_t flag_imu_f64 = 0x0001;  // IMU batch: values are f64 (else f32)

enum class ImuSensor : std::uint8_t { gyro = 1, accel = 2, mag = 3 };

// HELLO: the first packet of every connection.
struct Hello {
  std::uint16_t protocol_version = framing::protocol_version;
  std::int64_t device_time_ns = 0;  // device clock when the HELLO was sent, >= 0
  std::string kind = "phone";       // "phone", "rig", "imu", "camera", "gnss"
  std::string make, model;          // free text, UTF-8, <= 256 bytes each
  std::string serial;               // the device id: [A-Za-z0-9._:-]{0,128}; empty = none
  std::string platform = "android"; // body-axes convention: "android", "ios", "rig"
  std::string config_json;          // a JSON object (docs/CONFIG.md), <= 64 KiB; empty = "{}"
  std::string auth_token;           // TCP only; <= 256 bytes; empty = none
  bool operator==(const Hello&) const = default;
};

struct ImuSampleRecord {
  ImuSensor sensor = ImuSensor::gyro;
  std::int64_t device_time_ns = 0;      // >= 0
  std::array<double, 3> value{0, 0, 0}; // rad/s, m/s² specific force, or µT; body frame B
  bool operator==(const ImuSampleRecord&) const = default;
};

// IMU batch: 1..max_imu_batch_samples samples of any mix of sensors, in the device's order.
struct ImuBatch {
  bool f64 = false;  // wire precision; with false, values are rounded to float when encoded
  std::vector<ImuSampleRecord> samples;
  bool operator==(const ImuBatch&) const = default;
};

struct GnssFixRecord {
  std::int64_t device_time_ns = 0;  // device clock of the fix, >= 0
  std::int64_t utc_ns = 0;          // UTC of the fix, ns since 1970-01-01 (GNSS time); 0 = unknown
  double lat_deg = 0, lon_deg = 0;  // WGS84, [-90, 90] and [-180, 180]
  double h_ellipsoid_m = 0;         // above the WGS84 ellipsoid, [-2000, 100000]
  double horizontal_accuracy_m = 0; // 1-sigma, (0, 1e6]
  double vertical_accuracy_m = 0;   // 1-sigma, (0, 1e6]
  bool has_velocity = false;
  std::array<double, 3> velocity_enu_m_s{0, 0, 0};  // |component| <= 1000
  double speed_accuracy_m_s = 0;                    // 1-sigma, (0, 1000] when has_velocity
  bool operator==(const GnssFixRecord&) const = default;
};

enum class ImageEncoding : std::uint8_t { jpeg = 1, png = 2 };

struct CameraFrameRecord {
  std::int64_t exposure_start_device_ns = 0;  // >= 0
  std::int64_t exposure_ns = 0;               // [0, 60 s]
  std::uint64_t frame_number = 0;
  std::uint32_t width_px = 0, height_px = 0;  // [1, max_frame_dimension_px]
  ImageEncoding encoding = ImageEncoding::jpeg;
  bool has_intrinsics = false;
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;  // fx, fy in (0, 1e6]; cx in [-w, 2w], cy in [-h, 2h]
  std::vector<std::uint8_t> image;  // 1..max_frame_bytes, starting with the encoding's signature
  bool operator==(const CameraFrameRecord&) const = default;
};

struct Heartbeat {
  std::int64_t sender_time_ns = 0;  // the sender's clock (device clock, or host CLOCK_MONOTONIC)
  bool operator==(const Heartbeat&) const = default;
};

enum class HelloStatus : std::uint8_t {
  accepted = 0,
  bad_token = 1,
  unsupported_version = 2,
  server_full = 3,
  malformed_hello = 4,
};

struct HelloAck {
  std::uint16_t protocol_version = framing::protocol_version;
  HelloStatus status = HelloStatus::accepted;
  std::int64_t host_time_ns = 0;  // host CLOCK_MONOTONIC when sent
  std::string device_id;          // what the host calls this device (<= 128 bytes)
  std::string message;            // human-readable reason (<= 256 bytes)
  bool operator==(const HelloAck&) const = default;
};

// Host -> device: the rates and image size the host would like. 0 = the device's default;
// a device applies what it can and need not answer.
struct StreamRequest {
  float gyro_hz = 0, accel_hz = 0, mag_hz = 0, gnss_hz = 0, camera_fps = 0;  // [0, 10000]
  std::uint32_t camera_max_width_px = 0, camera_max_height_px = 0;         // [0, 16384]
  std::uint8_t jpeg_quality = 0;                                            // [0, 100]
  bool operator==(const StreamRequest&) const = default;
};

using Packet = std::variant<Hello, ImuBatch, GnssFixRecord, CameraFrameRecord, Heartbeat, HelloAck, StreamRequest>;

MessageType message_type(const Packet& packet);
const char* message_type_name(std::uint8_t type);  // "hello", ..., or "unknown"

// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78, init and final xor 0xFFFFFFFF).
// `crc` continues a previous call: crc32c(b, crc32c(a)) == crc32c(a ++ b).
std::uint32_t crc32c(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0);

// Appends the complete packet for `packet` with sequence number `sequence` to `out`.
// Throws std::invalid_argument when the packet breaks a wire limit of PROTOCOL.md (an empty or
// oversize IMU batch, an empty or oversize image, a string over its length limit); values are
// written as given (see packet_problem()).
void encode_packet(const Packet& packet, std::uint32_t sequence, std::vector<std::uint8_t>& out);
std::vector<std::uint8_t> encode_packet(const Packet& packet, std::uint32_t sequence);

// Encodes packets with the connection's running sequence number (starting at `first_sequence`).
class Encoder {
public:
  explicit Encoder(std::uint32_t first_sequence = 0) : next_(first_sequence) {}
  std::vector<std::uint8_t> encode(const Packet& packet) {
    return encode_packet(packet, next_++);
  }
  void encode(const Packet& packet, std::vector<std::uint8_t>& out) { encode_packet(packet, next_++, out); }
  std::uint32_t next_sequence() const { return next_; }

private:
  std::uint32_t next_;
};

// A device message as a protocol packet (for simulated phones): DeviceHello -> Hello (no
// token), a gyro/accel/mag sample -> a one-sample f64 ImuBatch, GnssFix -> GnssFixRecord
// (utc_ns 0: DeviceMessage does not carry UTC), CameraFrame -> CameraFrameRecord (encoding
// "jpeg"/"png", else std::invalid_argument). Host times are not sent (the host stamps arrival).
Packet to_packet(const base::core::DevicePayload& payload);

// The first rule of PROTOCOL.md the packet's values break (NaN, a range, a text rule, an image
// signature), naming the field; nullopt when a decoder would accept it. The encoder checks only
// the wire limits (lengths, counts, sizes), so tests can write packets a decoder must reject;
// simulated phones call this to check what they send.
std::optional<std::string> packet_problem(const Packet& packet);

// The device messages a decoded packet carries, with `host_ns` (arrival) stamped on each and
// `device` as their id: one per IMU sample, one for HELLO, GNSS and camera packets, none for
// heartbeats and host->device messages. The camera image is moved out of `packet`.
void append_device_messages(Packet&& packet, const std::string& device, std::int64_t host_ns,
                            std::vector<base::core::DeviceMessage>& out);

} // namespace ave::devices::framing
