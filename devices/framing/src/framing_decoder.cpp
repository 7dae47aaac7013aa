#include "devices/framing/framing_decoder.hpp"

#include "framing_checks.hpp"
#include "framing_wire.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace ave::devices::framing {

namespace {

using detail::Reader;

// The largest payload each type can have; a header announcing more is rejected at once, so a
// corrupt or hostile length never makes the decoder wait for (or buffer) bytes it will discard.
constexpr std::size_t hello_max_payload = 2 + 8 + 5 * 2 + 4 * max_message_text_bytes + base::core::max_device_id_bytes + 4 +
                                          base::core::max_device_config_bytes + 2 + max_token_bytes;
constexpr std::size_t imu_sample_bytes_f32 = 1 + 8 + 3 * 4;
constexpr std::size_t imu_sample_bytes_f64 = 1 + 8 + 3 * 8;
constexpr std::size_t imu_max_payload = 2 + max_imu_batch_samples * imu_sample_bytes_f64;
constexpr std::size_t gnss_payload = 92;
constexpr std::size_t heartbeat_payload = 8;
constexpr std::size_t hello_ack_max_payload = 2 + 1 + 1 + 8 + 2 + base::core::max_device_id_bytes + 2 + max_message_text_bytes;
constexpr std::size_t stream_request_payload = 32;

std::size_t max_payload_for(std::uint8_t type) {
  switch (static_cast<MessageType>(type)) {
  case MessageType::hello: return hello_max_payload;
  case MessageType::imu_batch: return imu_max_payload;
  case MessageType::gnss_fix: return gnss_payload;
  case MessageType::camera_frame: return max_payload_bytes;
  case MessageType::heartbeat: return heartbeat_payload;
  case MessageType::hello_ack: return hello_ack_max_payload;
  case MessageType::stream_request: return stream_request_payload;
  }
  return max_payload_bytes;  // unknown: framed by its length, skipped whole once its CRC checks
}

bool known_type(std::uint8_t type) {
  return (type >= 0x01 && type <= 0x05) || type == 0x81 || type == 0x82;
}

enum class Reject : std::uint8_t {
  none,
  truncated,
  trailing,
  bad_flags,
  bad_text,
  bad_dimensions,
  bad_image,
  non_finite,
  out_of_range,
};

Reject from_problem(detail::Problem p) {
  switch (p) {
  case detail::Problem::none: return Reject::none;
  case detail::Problem::non_finite: return Reject::non_finite;
  case detail::Problem::out_of_range: return Reject::out_of_range;
  case detail::Problem::bad_text: return Reject::bad_text;
  case detail::Problem::bad_dimensions: return Reject::bad_dimensions;
  case detail::Problem::bad_image: return Reject::bad_image;
  }
  return Reject::out_of_range;
}

// The end of a payload: fields ran out (truncated) or bytes are left over (trailing).
Reject finish(const Reader& r) {
  if (!r.ok()) return Reject::truncated;
  if (r.remaining() != 0) return Reject::trailing;
  return Reject::none;
}

Reject read_text(Reader& r, std::size_t limit, std::string& out) {
  const std::size_t n = r.u16();
  if (!r.ok()) return Reject::truncated;
  if (n > limit) return Reject::bad_text;
  out = r.text(n);
  return r.ok() ? Reject::none : Reject::truncated;
}

Reject decode(Reader& r, Hello& h) {
  h.protocol_version = r.u16();
  h.device_time_ns = r.i64();
  for (auto [field, limit] : {std::pair{&h.kind, max_message_text_bytes}, std::pair{&h.make, max_message_text_bytes},
                              std::pair{&h.model, max_message_text_bytes}, std::pair{&h.serial, base::core::max_device_id_bytes},
                              std::pair{&h.platform, max_message_text_bytes}}) {
    if (const auto e = read_text(r, limit, *field); e != Reject::none) return e;
  }
  const std::size_t config_len = r.u32();
  if (!r.ok()) return Reject::truncated;
  if (config_len > base::core::max_device_config_bytes) return Reject::bad_text;
  h.config_json = r.text(config_len);
  if (const auto e = read_text(r, max_token_bytes, h.auth_token); e != Reject::none) return e;
  return finish(r);
}

Reject decode(Reader& r, std::uint16_t flags, ImuBatch& b, DecoderCounters& counters) {
  b.f64 = (flags & flag_imu_f64) != 0;
  const std::size_t n = r.u16();
  if (!r.ok()) return Reject::truncated;
  if (n == 0 || n > max_imu_batch_samples) return Reject::bad_dimensions;
  const std::size_t each = b.f64 ? imu_sample_bytes_f64 : imu_sample_bytes_f32;
  if (r.remaining() < n * each) return Reject::truncated;
  if (r.remaining() > n * each) return Reject::trailing;
  b.samples.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t sensor = r.u8();
    ImuSampleRecord s;
    s.device_time_ns = r.i64();
    for (double& v : s.value) v = b.f64 ? r.f64() : static_cast<double>(r.f32());
    if (sensor < 1 || sensor > 3) {
      ++counters.unknown_sensor;
      continue;
    }
    s.sensor = static_cast<ImuSensor>(sensor);
    if (const auto f = detail::check_imu_sample(s)) {
      if (f.problem == detail::Problem::non_finite) ++counters.non_finite;
      else ++counters.out_of_range;
      continue;
    }
    b.samples.push_back(s);
  }
  return finish(r);
}

Reject decode(Reader& r, GnssFixRecord& g) {
  g.device_time_ns = r.i64();
  g.utc_ns = r.i64();
  g.lat_deg = r.f64();
  g.lon_deg = r.f64();
  g.h_ellipsoid_m = r.f64();
  g.horizontal_accuracy_m = r.f64();
  g.vertical_accuracy_m = r.f64();
  const std::uint32_t fields = r.u32();
  for (double& v : g.velocity_enu_m_s) v = r.f64();
  g.speed_accuracy_m_s = r.f64();
  if (const auto e = finish(r); e != Reject::none) return e;
  if ((fields & ~1U) != 0) return Reject::bad_flags;
  g.has_velocity = (fields & 1U) != 0;
  // Without velocity its fields are "sent and ignored" (PROTOCOL.md): whatever bytes a device put
  // there (NaN included) must not reach anyone, and the packet must equal its re-encoding.
  if (!g.has_velocity) {
    g.velocity_enu_m_s = {0, 0, 0};
    g.speed_accuracy_m_s = 0;
  }
  return Reject::none;
}

Reject decode(Reader& r, CameraFrameRecord& f) {
  f.exposure_start_device_ns = r.i64();
  f.exposure_ns = r.i64();
  f.frame_number = r.u64();
  f.width_px = r.u32();
  f.height_px = r.u32();
  const std::uint8_t encoding = r.u8();
  const std::uint8_t fields = r.u8();
  const std::uint16_t reserved = r.u16();
  f.fx_px = r.f64();
  f.fy_px = r.f64();
  f.cx_px = r.f64();
  f.cy_px = r.f64();
  const std::size_t image_len = r.u32();
  if (!r.ok()) return Reject::truncated;
  if ((fields & ~1U) != 0 || reserved != 0) return Reject::bad_flags;
  if (encoding != 1 && encoding != 2) return Reject::bad_image;
  if (image_len == 0 || image_len > base::core::max_frame_bytes) return Reject::bad_dimensions;
  if (r.remaining() < image_len) return Reject::truncated;
  if (r.remaining() > image_len) return Reject::trailing;
  f.encoding = static_cast<ImageEncoding>(encoding);
  f.has_intrinsics = (fields & 1U) != 0;
  if (!f.has_intrinsics) f.fx_px = f.fy_px = f.cx_px = f.cy_px = 0;
  // Checked before the copy so an absurd frame costs no allocation.
  if (f.width_px < 1 || f.height_px < 1 || f.width_px > static_cast<std::uint32_t>(base::core::max_frame_dimension_px) ||
      f.height_px > static_cast<std::uint32_t>(base::core::max_frame_dimension_px)) {
    return Reject::bad_dimensions;
  }
  const auto img = r.span(image_len);
  f.image.assign(img.begin(), img.end());
  return finish(r);
}

Reject decode(Reader& r, Heartbeat& h) {
  h.sender_time_ns = r.i64();
  return finish(r);
}

Reject decode(Reader& r, HelloAck& a) {
  a.protocol_version = r.u16();
  const std::uint8_t status = r.u8();
  const std::uint8_t reserved = r.u8();
  a.host_time_ns = r.i64();
  if (!r.ok()) return Reject::truncated;
  if (reserved != 0) return Reject::bad_flags;
  a.status = static_cast<HelloStatus>(status);  // range-checked by check_packet
  if (const auto e = read_text(r, base::core::max_device_id_bytes, a.device_id); e != Reject::none) return e;
  if (const auto e = read_text(r, max_message_text_bytes, a.message); e != Reject::none) return e;
  return finish(r);
}

Reject decode(Reader& r, StreamRequest& q) {
  q.gyro_hz = r.f32();
  q.accel_hz = r.f32();
  q.mag_hz = r.f32();
  q.gnss_hz = r.f32();
  q.camera_fps = r.f32();
  q.camera_max_width_px = r.u32();
  q.camera_max_height_px = r.u32();
  q.jpeg_quality = r.u8();
  const std::uint8_t r1 = r.u8();
  const std::uint16_t r2 = r.u16();
  if (const auto e = finish(r); e != Reject::none) return e;
  return (r1 != 0 || r2 != 0) ? Reject::bad_flags : Reject::none;
}

const char* reject_name(Reject e) {
  switch (e) {
  case Reject::none: return "none";
  case Reject::truncated: return "truncated payload";
  case Reject::trailing: return "trailing bytes";
  case Reject::bad_flags: return "flag bits not defined";
  case Reject::bad_text: return "a text over its length limit";
  case Reject::bad_dimensions: return "a size out of range";
  case Reject::bad_image: return "a bad image";
  case Reject::non_finite: return "a non-finite value";
  case Reject::out_of_range: return "a value out of range";
  }
  return "rejected";
}

void count(Reject e, DecoderCounters& c) {
  switch (e) {
  case Reject::none: break;
  case Reject::truncated: ++c.truncated_payload; break;
  case Reject::trailing: ++c.trailing_bytes; break;
  case Reject::bad_flags: ++c.bad_flags; break;
  case Reject::bad_text: ++c.bad_text; break;
  case Reject::bad_dimensions: ++c.bad_dimensions; break;
  case Reject::bad_image: ++c.bad_image; break;
  case Reject::non_finite: ++c.non_finite; break;
  case Reject::out_of_range: ++c.out_of_range; break;
  }
}

} // namespace

StreamDecoder::StreamDecoder(std::string fallback_device_id, std::size_t push_chunk_bytes)
    : fallback_(std::move(fallback_device_id)), device_id_(fallback_), chunk_(std::max<std::size_t>(push_chunk_bytes, 4096)) {
  if (fallback_.empty() || fallback_.size() > base::core::max_device_id_bytes) {
    throw std::invalid_argument("framing: the fallback device id must be 1.." + std::to_string(base::core::max_device_id_bytes) +
                                " bytes");
  }
}

void StreamDecoder::push(std::span<const std::uint8_t> bytes, std::int64_t host_ns) {
  host_ns_ = host_ns;
  counters_.bytes_received += bytes.size();
  std::size_t off = 0;
  while (off < bytes.size()) {
    const std::size_t n = std::min(bytes.size() - off, chunk_);
    if (begin_ > 0) {
      buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(begin_));
      begin_ = 0;
    }
    // Grow geometrically but never past one max packet plus one chunk: the parser never leaves
    // more than a partial packet (< max_packet_bytes) behind.
    if (buf_.size() + n > buf_.capacity()) {
      buf_.reserve(std::min(std::max(buf_.size() + n, 2 * buf_.capacity()), max_buffer_bytes()));
    }
    buf_.insert(buf_.end(), bytes.begin() + static_cast<std::ptrdiff_t>(off),
                bytes.begin() + static_cast<std::ptrdiff_t>(off + n));
    off += n;
    parse();
  }
  if (begin_ > 0) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(begin_));
    begin_ = 0;
  }
  // Give back a big frame's buffer once it is done, so an idle connection holds little.
  if (buf_.capacity() > 4 * chunk_ && buf_.size() < chunk_) {
    std::vector<std::uint8_t> smaller;
    smaller.reserve(chunk_);
    smaller.assign(buf_.begin(), buf_.end());
    buf_.swap(smaller);
  }
}

void StreamDecoder::parse() {
  const std::size_t end = buf_.size();
  std::size_t p = begin_;
  const auto skip = [&](std::uint64_t& reason) {
    ++reason;
    ++counters_.bytes_skipped;
    ++p;
  };
  while (p < end) {
    // Scan for the magic; a tail that is a prefix of it is kept for the next push.
    std::size_t q = p;
    while (q < end) {
      const void* hit = std::memchr(&buf_[q], packet_magic[0], end - q);
      if (hit == nullptr) {
        q = end;
        break;
      }
      q = static_cast<std::size_t>(static_cast<const std::uint8_t*>(hit) - buf_.data());
      const std::size_t avail = std::min<std::size_t>(end - q, packet_magic.size());
      if (std::equal(packet_magic.begin(), packet_magic.begin() + static_cast<std::ptrdiff_t>(avail), buf_.begin() + static_cast<std::ptrdiff_t>(q))) {
        break;
      }
      ++q;
    }
    counters_.bytes_skipped += q - p;
    p = q;
    if (end - p < header_bytes) break;
    const std::uint8_t* h = &buf_[p];
    if (detail::get_u32(h + 16) != crc32c(std::span<const std::uint8_t>(h, 16))) {
      skip(counters_.header_crc_errors);
      continue;
    }
    if (h[4] != protocol_version) {
      if (h[5] == static_cast<std::uint8_t>(MessageType::hello)) reject_hello(HelloStatus::unsupported_version, "protocol version " + std::to_string(h[4]));
      skip(counters_.bad_version);
      continue;
    }
    const std::uint8_t type = h[5];
    const std::uint16_t flags = detail::get_u16(h + 6);
    const std::uint32_t seq = detail::get_u32(h + 8);
    const std::size_t len = detail::get_u32(h + 12);
    if (len > max_payload_for(type)) {
      skip(counters_.oversize_length);
      continue;
    }
    const std::size_t total = header_bytes + len + trailer_bytes;
    if (end - p < total) break;  // wait for the rest
    if (detail::get_u32(h + header_bytes + len) != crc32c(std::span<const std::uint8_t>(h, header_bytes + len))) {
      skip(counters_.payload_crc_errors);
      continue;
    }
    accept(p, type, flags, seq, len);
    p += total;
  }
  begin_ = p;
}

void StreamDecoder::track_sequence(std::uint8_t type, std::uint32_t seq) {
  if (type == static_cast<std::uint8_t>(MessageType::hello) || !expected_seq_) {
    expected_seq_ = seq + 1;
    return;
  }
  const std::uint32_t ahead = seq - *expected_seq_;  // modulo 2^32: wrap-around is no gap
  if (ahead != 0) {
    if (ahead < 0x80000000U) counters_.sequence_gaps += ahead;
    else ++counters_.sequence_resets;
  }
  expected_seq_ = seq + 1;
}

void StreamDecoder::accept(std::size_t at, std::uint8_t type, std::uint16_t flags, std::uint32_t seq,
                           std::size_t payload_len) {
  track_sequence(type, seq);
  if (!known_type(type)) {
    ++counters_.unknown_type;
    return;
  }
  const std::uint16_t allowed = type == static_cast<std::uint8_t>(MessageType::imu_batch) ? flag_imu_f64 : 0;
  if ((flags & ~allowed) != 0) {
    ++counters_.bad_flags;
    return;
  }
  Reader r(std::span<const std::uint8_t>(&buf_[at + header_bytes], payload_len));
  Packet packet;
  Reject e = Reject::none;
  switch (static_cast<MessageType>(type)) {
  case MessageType::hello: e = decode(r, packet.emplace<Hello>()); break;
  case MessageType::imu_batch: e = decode(r, flags, packet.emplace<ImuBatch>(), counters_); break;
  case MessageType::gnss_fix: e = decode(r, packet.emplace<GnssFixRecord>()); break;
  case MessageType::camera_frame: e = decode(r, packet.emplace<CameraFrameRecord>()); break;
  case MessageType::heartbeat: e = decode(r, packet.emplace<Heartbeat>()); break;
  case MessageType::hello_ack: e = decode(r, packet.emplace<HelloAck>()); break;
  case MessageType::stream_request: e = decode(r, packet.emplace<StreamRequest>()); break;
  }
  if (const auto* batch = std::get_if<ImuBatch>(&packet); e == Reject::none && batch && batch->samples.empty()) {
    ++counters_.packets_accepted;  // well-formed; each of its samples was rejected and counted
    return;
  }
  std::string why;
  if (e == Reject::none) {
    if (const auto f = detail::check_packet(packet)) {
      e = from_problem(f.problem);
      why = f.what;
    }
  }
  if (e != Reject::none) {
    count(e, counters_);
    if (type == static_cast<std::uint8_t>(MessageType::hello)) {
      const bool version = why == "hello.protocol_version";
      reject_hello(version ? HelloStatus::unsupported_version : HelloStatus::malformed_hello,
                   version ? "protocol version " + std::to_string(std::get<Hello>(packet).protocol_version)
                           : (why.empty() ? std::string(reject_name(e)) : why));
    }
    return;
  }
  ++counters_.packets_accepted;
  if (const auto* hello = std::get_if<Hello>(&packet)) {
    device_id_ = hello->serial.empty() ? fallback_ : hello->serial;
    last_hello_ = *hello;
  }
  packets_.push_back(DecodedPacket{std::move(packet), seq, host_ns_, device_id_});
}

void StreamDecoder::reject_hello(HelloStatus status, std::string reason) {
  if (rejected_hellos_.size() < 16) rejected_hellos_.push_back(RejectedHello{status, std::move(reason)});
}

std::optional<RejectedHello> StreamDecoder::pop_rejected_hello() {
  if (rejected_hellos_.empty()) return std::nullopt;
  RejectedHello r = std::move(rejected_hellos_.front());
  rejected_hellos_.pop_front();
  return r;
}

std::optional<DecodedPacket> StreamDecoder::pop_packet() {
  if (packets_.empty()) return std::nullopt;
  DecodedPacket p = std::move(packets_.front());
  packets_.pop_front();
  return p;
}

std::optional<base::core::DeviceMessage> StreamDecoder::pop() {
  while (pending_.empty()) {
    auto p = pop_packet();
    if (!p) return std::nullopt;
    append_device_messages(std::move(p->packet), p->device, p->host_ns, pending_);
    std::reverse(pending_.begin(), pending_.end());
  }
  base::core::DeviceMessage m = std::move(pending_.back());
  pending_.pop_back();
  ++counters_.messages_out;
  return m;
}

} // namespace ave::devices::framing
