#include "devices/framing/framing_protocol.hpp"

#include "ave/base/core/image_header.hpp"

#include "framing_checks.hpp"
#include "framing_wire.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>
#include <type_traits>

namespace ave::devices::framing {

namespace {

// Slicing-by-8 tables for the reflected Castagnoli polynomial, built at compile time.
struct Crc32cTables {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  constexpr Crc32cTables() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1U) ? (c >> 1) ^ 0x82F63B78U : c >> 1;
      t[0][i] = c;
    }
    for (std::size_t s = 1; s < 8; ++s) {
      for (std::size_t i = 0; i < 256; ++i) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFFU];
    }
  }
};
constexpr Crc32cTables crc_tables{};

} // namespace

std::uint32_t crc32c(std::span<const std::uint8_t> bytes, std::uint32_t crc) {
  const auto& t = crc_tables.t;
  std::uint32_t c = ~crc;
  const std::uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  while (n >= 8) {
    const std::uint32_t lo = c ^ (static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
                                  static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24);
    c = t[7][lo & 0xFFU] ^ t[6][(lo >> 8) & 0xFFU] ^ t[5][(lo >> 16) & 0xFFU] ^ t[4][lo >> 24] ^ t[3][p[4]] ^
        t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
    p += 8;
    n -= 8;
  }
  while (n-- > 0) c = (c >> 8) ^ t[0][(c ^ *p++) & 0xFFU];
  return ~c;
}

MessageType message_type(const Packet& packet) {
  return std::visit(
      [](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, Hello>) return MessageType::hello;
        else if constexpr (std::is_same_v<T, ImuBatch>) return MessageType::imu_batch;
        else if constexpr (std::is_same_v<T, GnssFixRecord>) return MessageType::gnss_fix;
        else if constexpr (std::is_same_v<T, CameraFrameRecord>) return MessageType::camera_frame;
        else if constexpr (std::is_same_v<T, Heartbeat>) return MessageType::heartbeat;
        else if constexpr (std::is_same_v<T, HelloAck>) return MessageType::hello_ack;
        else return MessageType::stream_request;
      },
      packet);
}

const char* message_type_name(std::uint8_t type) {
  switch (type) {
  case 0x01: return "hello";
  case 0x02: return "imu_batch";
  case 0x03: return "gnss_fix";
  case 0x04: return "camera_frame";
  case 0x05: return "heartbeat";
  case 0x81: return "hello_ack";
  case 0x82: return "stream_request";
  default: return "unknown";
  }
}

namespace detail {

namespace {

bool finite3(const std::array<double, 3>& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}
bool within3(const std::array<double, 3>& v, double limit) {
  return std::abs(v[0]) <= limit && std::abs(v[1]) <= limit && std::abs(v[2]) <= limit;
}
Finding fail(Problem p, std::string what) { return Finding{p, std::move(what)}; }

// UTF-8 without C0 controls or DEL (texts end up in logs, the store and the UI).
bool plain_utf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7F) return false;
    if (c < 0x80) {
      ++i;
      continue;
    }
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if ((c & 0xE0U) == 0xC0U) { n = 1; cp = c & 0x1FU; }
    else if ((c & 0xF0U) == 0xE0U) { n = 2; cp = c & 0x0FU; }
    else if ((c & 0xF8U) == 0xF0U) { n = 3; cp = c & 0x07U; }
    else return false;
    if (i + n >= s.size()) return false;
    for (std::size_t k = 1; k <= n; ++k) {
      const auto cc = static_cast<unsigned char>(s[i + k]);
      if ((cc & 0xC0U) != 0x80U) return false;
      cp = (cp << 6) | (cc & 0x3FU);
    }
    const std::uint32_t min_cp = n == 1 ? 0x80U : n == 2 ? 0x800U : 0x10000U;
    if (cp < min_cp || cp > 0x10FFFFU || (cp >= 0xD800U && cp <= 0xDFFFU)) return false;
    i += n + 1;
  }
  return true;
}

bool valid_serial(const std::string& s) {
  if (s.size() > base::core::max_device_id_bytes) return false;
  return std::all_of(s.begin(), s.end(), [](char ch) {
    return (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '.' ||
           ch == '_' || ch == ':' || ch == '-';
  });
}

bool one_of(const std::string& s, std::initializer_list<const char*> options) {
  return std::any_of(options.begin(), options.end(), [&](const char* o) { return s == o; });
}

// The deepest nesting of objects and arrays in JSON text (strings skipped); counting stops past
// `limit`, so any text costs one pass and no recursion.
std::size_t json_depth(const std::string& s, std::size_t limit) {
  std::size_t depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : s) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      deepest = std::max(deepest, ++depth);
      if (deepest > limit) return deepest;
    } else if ((c == '}' || c == ']') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}

bool json_object(const std::string& s) {
  if (s.empty()) return true;
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos || s[first] != '{') return false;
  // The depth first: a deep document is refused here, at the boundary, before any reader (the
  // store's json_valid among them) recurses into it. accept() parses without building a document.
  return json_depth(s, base::core::max_device_config_depth) <= base::core::max_device_config_depth && nlohmann::json::accept(s);
}

bool has_signature(const std::vector<std::uint8_t>& image, ImageEncoding e) {
  static constexpr std::array<std::uint8_t, 3> jpeg{0xFF, 0xD8, 0xFF};
  static constexpr std::array<std::uint8_t, 8> png{0x89, 0x50, 0x4E, 0x47, 0x0D, 0x0A, 0x1A, 0x0A};
  if (e == ImageEncoding::jpeg) return image.size() >= jpeg.size() && std::equal(jpeg.begin(), jpeg.end(), image.begin());
  if (e == ImageEncoding::png) return image.size() >= png.size() && std::equal(png.begin(), png.end(), image.begin());
  return false;
}

bool in(double v, double lo, double hi) { return v >= lo && v <= hi; }

Finding check(const Hello& h) {
  if (h.protocol_version != protocol_version) return fail(Problem::out_of_range, "hello.protocol_version");
  if (h.device_time_ns < 0 || h.device_time_ns > base::core::max_device_time_ns) return fail(Problem::out_of_range, "hello.device_time_ns");
  if (!one_of(h.kind, {"phone", "rig", "imu", "camera", "gnss"})) return fail(Problem::bad_text, "hello.kind");
  if (!plain_utf8(h.make) || h.make.size() > max_message_text_bytes) return fail(Problem::bad_text, "hello.make");
  if (!plain_utf8(h.model) || h.model.size() > max_message_text_bytes) return fail(Problem::bad_text, "hello.model");
  if (!valid_serial(h.serial)) return fail(Problem::bad_text, "hello.serial");
  if (!one_of(h.platform, {"android", "ios", "rig"})) return fail(Problem::bad_text, "hello.platform");
  if (h.config_json.size() > base::core::max_device_config_bytes || !json_object(h.config_json)) {
    return fail(Problem::bad_text, "hello.config_json");
  }
  if (h.auth_token.size() > max_token_bytes) return fail(Problem::bad_text, "hello.auth_token");
  return {};
}

Finding check(const ImuBatch& b) {
  if (b.samples.empty() || b.samples.size() > max_imu_batch_samples) {
    return fail(Problem::bad_dimensions, "imu_batch.count");
  }
  return {};
}

Finding check(const GnssFixRecord& g) {
  const bool finite = std::isfinite(g.lat_deg) && std::isfinite(g.lon_deg) && std::isfinite(g.h_ellipsoid_m) &&
                      std::isfinite(g.horizontal_accuracy_m) && std::isfinite(g.vertical_accuracy_m) &&
                      (!g.has_velocity || (finite3(g.velocity_enu_m_s) && std::isfinite(g.speed_accuracy_m_s)));
  if (!finite) return fail(Problem::non_finite, "gnss_fix");
  // Bounded far below INT64_MAX, so no sum of a time and a window or exposure overflows.
  if (g.device_time_ns < 0 || g.device_time_ns > base::core::max_device_time_ns) return fail(Problem::out_of_range, "gnss_fix.device_time_ns");
  if (g.utc_ns < 0 || g.utc_ns > base::core::max_device_time_ns) return fail(Problem::out_of_range, "gnss_fix.utc_ns");
  if (!in(g.lat_deg, -90, 90)) return fail(Problem::out_of_range, "gnss_fix.lat_deg");
  if (!in(g.lon_deg, -180, 180)) return fail(Problem::out_of_range, "gnss_fix.lon_deg");
  if (!in(g.h_ellipsoid_m, -2000, 100000)) return fail(Problem::out_of_range, "gnss_fix.h_ellipsoid_m");
  if (!(g.horizontal_accuracy_m > 0 && g.horizontal_accuracy_m <= 1e6)) {
    return fail(Problem::out_of_range, "gnss_fix.horizontal_accuracy_m");
  }
  if (!(g.vertical_accuracy_m > 0 && g.vertical_accuracy_m <= 1e6)) {
    return fail(Problem::out_of_range, "gnss_fix.vertical_accuracy_m");
  }
  if (g.has_velocity) {
    if (!within3(g.velocity_enu_m_s, 1000)) return fail(Problem::out_of_range, "gnss_fix.velocity_enu_m_s");
    if (!(g.speed_accuracy_m_s > 0 && g.speed_accuracy_m_s <= 1000)) {
      return fail(Problem::out_of_range, "gnss_fix.speed_accuracy_m_s");
    }
  }
  return {};
}

Finding check(const CameraFrameRecord& f) {
  if (f.width_px < 1 || f.height_px < 1 || f.width_px > static_cast<std::uint32_t>(base::core::max_frame_dimension_px) ||
      f.height_px > static_cast<std::uint32_t>(base::core::max_frame_dimension_px)) {
    return fail(Problem::bad_dimensions, "camera_frame.width_px/height_px");
  }
  if (f.image.empty() || f.image.size() > base::core::max_frame_bytes) return fail(Problem::bad_dimensions, "camera_frame.image");
  if (f.exposure_start_device_ns < 0 || f.exposure_start_device_ns > base::core::max_device_time_ns)
    return fail(Problem::out_of_range, "camera_frame.exposure_start_device_ns");
  if (f.exposure_ns < 0 || f.exposure_ns > 60'000'000'000LL) return fail(Problem::out_of_range, "camera_frame.exposure_ns");
  if (f.has_intrinsics) {
    if (!(std::isfinite(f.fx_px) && std::isfinite(f.fy_px) && std::isfinite(f.cx_px) && std::isfinite(f.cy_px))) {
      return fail(Problem::non_finite, "camera_frame.intrinsics");
    }
    const double w = f.width_px, h = f.height_px;
    if (!(f.fx_px > 0 && f.fx_px <= 1e6 && f.fy_px > 0 && f.fy_px <= 1e6) || !in(f.cx_px, -w, 2 * w) ||
        !in(f.cy_px, -h, 2 * h)) {
      return fail(Problem::out_of_range, "camera_frame.intrinsics");
    }
  }
  if (!has_signature(f.image, f.encoding)) return fail(Problem::bad_image, "camera_frame.image signature");
  // Read far enough to know it is a whole image of the size it claims, before anyone stores it.
  const auto header = base::core::read_image_header(
      f.image, f.encoding == ImageEncoding::png ? base::core::ImageFormat::png : base::core::ImageFormat::jpeg);
  if (!header) return fail(Problem::bad_image, "camera_frame.image: " + header.problem);
  if (header.width_px != f.width_px || header.height_px != f.height_px)
    return fail(Problem::bad_image, "camera_frame.image size differs from width_px/height_px");
  return {};
}

Finding check(const Heartbeat&) { return {}; }

Finding check(const HelloAck& a) {
  if (static_cast<std::uint8_t>(a.status) > static_cast<std::uint8_t>(HelloStatus::malformed_hello)) {
    return fail(Problem::out_of_range, "hello_ack.status");
  }
  if (a.device_id.size() > base::core::max_device_id_bytes || !plain_utf8(a.device_id)) return fail(Problem::bad_text, "hello_ack.device_id");
  if (a.message.size() > max_message_text_bytes || !plain_utf8(a.message)) return fail(Problem::bad_text, "hello_ack.message");
  return {};
}

Finding check(const StreamRequest& r) {
  for (const float hz : {r.gyro_hz, r.accel_hz, r.mag_hz, r.gnss_hz, r.camera_fps}) {
    if (!std::isfinite(hz)) return fail(Problem::non_finite, "stream_request rate");
    if (hz < 0 || hz > 10000) return fail(Problem::out_of_range, "stream_request rate");
  }
  if (r.camera_max_width_px > static_cast<std::uint32_t>(base::core::max_frame_dimension_px) ||
      r.camera_max_height_px > static_cast<std::uint32_t>(base::core::max_frame_dimension_px)) {
    return fail(Problem::bad_dimensions, "stream_request.camera_max_width_px/height_px");
  }
  if (r.jpeg_quality > 100) return fail(Problem::out_of_range, "stream_request.jpeg_quality");
  return {};
}

} // namespace

Finding check_imu_sample(const ImuSampleRecord& s) {
  if (!finite3(s.value)) return fail(Problem::non_finite, "imu sample value");
  if (s.device_time_ns < 0 || s.device_time_ns > base::core::max_device_time_ns) return fail(Problem::out_of_range, "imu sample device_time_ns");
  switch (s.sensor) {
  case ImuSensor::gyro:
    return within3(s.value, max_abs_gyro_rad_s) ? Finding{} : fail(Problem::out_of_range, "gyro value");
  case ImuSensor::accel:
    return within3(s.value, max_abs_accel_m_s2) ? Finding{} : fail(Problem::out_of_range, "accel value");
  case ImuSensor::mag:
    return within3(s.value, max_abs_mag_uT) ? Finding{} : fail(Problem::out_of_range, "mag value");
  }
  return fail(Problem::out_of_range, "imu sample sensor");
}

Finding check_packet(const Packet& packet) {
  return std::visit([](const auto& p) { return check(p); }, packet);
}

} // namespace detail

std::optional<std::string> packet_problem(const Packet& packet) {
  if (auto f = detail::check_packet(packet)) return f.what;
  if (const auto* b = std::get_if<ImuBatch>(&packet)) {
    for (std::size_t i = 0; i < b->samples.size(); ++i) {
      if (auto f = detail::check_imu_sample(b->samples[i])) return f.what + " (sample " + std::to_string(i) + ")";
    }
  }
  return std::nullopt;
}

namespace {

using detail::Writer;

void put_text(Writer& w, const std::string& s, std::size_t limit, const char* field) {
  if (s.size() > limit) {
    throw std::invalid_argument(std::string("framing: ") + field + " is " + std::to_string(s.size()) +
                                " bytes, over the limit of " + std::to_string(limit));
  }
  w.u16(static_cast<std::uint16_t>(s.size()));
  w.bytes(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
}

std::uint16_t write_payload(Writer& w, const Hello& h) {
  w.u16(h.protocol_version);
  w.i64(h.device_time_ns);
  put_text(w, h.kind, max_message_text_bytes, "hello.kind");
  put_text(w, h.make, max_message_text_bytes, "hello.make");
  put_text(w, h.model, max_message_text_bytes, "hello.model");
  put_text(w, h.serial, base::core::max_device_id_bytes, "hello.serial");
  put_text(w, h.platform, max_message_text_bytes, "hello.platform");
  if (h.config_json.size() > base::core::max_device_config_bytes) throw std::invalid_argument("framing: hello.config_json over 64 KiB");
  w.u32(static_cast<std::uint32_t>(h.config_json.size()));
  w.bytes(reinterpret_cast<const std::uint8_t*>(h.config_json.data()), h.config_json.size());
  put_text(w, h.auth_token, max_token_bytes, "hello.auth_token");
  return 0;
}

std::uint16_t write_payload(Writer& w, const ImuBatch& b) {
  if (b.samples.empty() || b.samples.size() > max_imu_batch_samples) {
    throw std::invalid_argument("framing: an IMU batch holds 1.." + std::to_string(max_imu_batch_samples) +
                                " samples, not " + std::to_string(b.samples.size()));
  }
  w.u16(static_cast<std::uint16_t>(b.samples.size()));
  for (const auto& s : b.samples) {
    w.u8(static_cast<std::uint8_t>(s.sensor));
    w.i64(s.device_time_ns);
    for (const double v : s.value) {
      if (b.f64) w.f64(v);
      else w.f32(static_cast<float>(v));
    }
  }
  return b.f64 ? flag_imu_f64 : 0;
}

std::uint16_t write_payload(Writer& w, const GnssFixRecord& g) {
  w.i64(g.device_time_ns);
  w.i64(g.utc_ns);
  w.f64(g.lat_deg);
  w.f64(g.lon_deg);
  w.f64(g.h_ellipsoid_m);
  w.f64(g.horizontal_accuracy_m);
  w.f64(g.vertical_accuracy_m);
  w.u32(g.has_velocity ? 1U : 0U);
  for (const double v : g.velocity_enu_m_s) w.f64(v);
  w.f64(g.speed_accuracy_m_s);
  return 0;
}

std::uint16_t write_payload(Writer& w, const CameraFrameRecord& f) {
  if (f.image.empty() || f.image.size() > base::core::max_frame_bytes) {
    throw std::invalid_argument("framing: a camera image holds 1.." + std::to_string(base::core::max_frame_bytes) + " bytes, not " +
                                std::to_string(f.image.size()));
  }
  w.i64(f.exposure_start_device_ns);
  w.i64(f.exposure_ns);
  w.u64(f.frame_number);
  w.u32(f.width_px);
  w.u32(f.height_px);
  w.u8(static_cast<std::uint8_t>(f.encoding));
  w.u8(f.has_intrinsics ? 1 : 0);
  w.u16(0);
  w.f64(f.fx_px);
  w.f64(f.fy_px);
  w.f64(f.cx_px);
  w.f64(f.cy_px);
  w.u32(static_cast<std::uint32_t>(f.image.size()));
  w.bytes(f.image.data(), f.image.size());
  return 0;
}

std::uint16_t write_payload(Writer& w, const Heartbeat& h) {
  w.i64(h.sender_time_ns);
  return 0;
}

std::uint16_t write_payload(Writer& w, const HelloAck& a) {
  w.u16(a.protocol_version);
  w.u8(static_cast<std::uint8_t>(a.status));
  w.u8(0);
  w.i64(a.host_time_ns);
  put_text(w, a.device_id, base::core::max_device_id_bytes, "hello_ack.device_id");
  put_text(w, a.message, max_message_text_bytes, "hello_ack.message");
  return 0;
}

std::uint16_t write_payload(Writer& w, const StreamRequest& r) {
  w.f32(r.gyro_hz);
  w.f32(r.accel_hz);
  w.f32(r.mag_hz);
  w.f32(r.gnss_hz);
  w.f32(r.camera_fps);
  w.u32(r.camera_max_width_px);
  w.u32(r.camera_max_height_px);
  w.u8(r.jpeg_quality);
  w.u8(0);
  w.u16(0);
  return 0;
}

} // namespace

void encode_packet(const Packet& packet, std::uint32_t sequence, std::vector<std::uint8_t>& out) {
  const std::size_t start = out.size();
  Writer w(out);
  w.bytes(packet_magic.data(), packet_magic.size());
  w.u8(protocol_version);
  w.u8(static_cast<std::uint8_t>(message_type(packet)));
  w.u16(0);  // flags, patched below
  w.u32(sequence);
  w.u32(0);  // payload length, patched below
  w.u32(0);  // header CRC, patched below
  try {
    const std::uint16_t flags = std::visit([&](const auto& p) { return write_payload(w, p); }, packet);
    const std::size_t payload_len = out.size() - start - header_bytes;
    detail::put_u16(&out[start + 6], flags);
    detail::put_u32(&out[start + 12], static_cast<std::uint32_t>(payload_len));
    detail::put_u32(&out[start + 16], crc32c(std::span<const std::uint8_t>(&out[start], 16)));
    const std::uint32_t crc = crc32c(std::span<const std::uint8_t>(&out[start], header_bytes + payload_len));
    w.u32(crc);
  } catch (...) {
    out.resize(start);  // never leave half a packet in a stream
    throw;
  }
}

std::vector<std::uint8_t> encode_packet(const Packet& packet, std::uint32_t sequence) {
  std::vector<std::uint8_t> out;
  encode_packet(packet, sequence, out);
  return out;
}

Packet to_packet(const base::core::DevicePayload& payload) {
  return std::visit(
      [](const auto& p) -> Packet {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, base::core::DeviceHello>) {
          Hello h;
          h.device_time_ns = p.t.device_ns;
          h.kind = p.kind;
          h.make = p.make;
          h.model = p.model;
          h.serial = p.serial;
          h.platform = p.platform;
          h.config_json = p.config_json;
          return h;
        } else if constexpr (std::is_same_v<T, base::core::GnssFix>) {
          GnssFixRecord g;
          g.device_time_ns = p.t.device_ns;
          g.lat_deg = p.lat_deg;
          g.lon_deg = p.lon_deg;
          g.h_ellipsoid_m = p.h_ellipsoid_m;
          g.horizontal_accuracy_m = p.horizontal_accuracy_m;
          g.vertical_accuracy_m = p.vertical_accuracy_m;
          if (p.velocity_enu_m_s) {
            g.has_velocity = true;
            g.velocity_enu_m_s = {p.velocity_enu_m_s->x(), p.velocity_enu_m_s->y(), p.velocity_enu_m_s->z()};
            g.speed_accuracy_m_s = p.speed_accuracy_m_s;
          }
          return g;
        } else if constexpr (std::is_same_v<T, base::core::CameraFrame>) {
          CameraFrameRecord f;
          f.exposure_start_device_ns = p.timing.exposure_start.device_ns;
          f.exposure_ns = p.timing.exposure_ns;
          f.frame_number = p.timing.frame_id;
          if (p.width_px < 0 || p.height_px < 0) throw std::invalid_argument("framing: negative camera frame size");
          f.width_px = static_cast<std::uint32_t>(p.width_px);
          f.height_px = static_cast<std::uint32_t>(p.height_px);
          if (p.encoding == "jpeg") f.encoding = ImageEncoding::jpeg;
          else if (p.encoding == "png") f.encoding = ImageEncoding::png;
          else throw std::invalid_argument("framing: camera frame encoding '" + p.encoding + "' is not jpeg or png");
          f.has_intrinsics = p.fx_px > 0 || p.fy_px > 0 || p.cx_px != 0 || p.cy_px != 0;
          f.fx_px = p.fx_px;
          f.fy_px = p.fy_px;
          f.cx_px = p.cx_px;
          f.cy_px = p.cy_px;
          f.image = p.data;
          return f;
        } else {
          ImuBatch b;
          b.f64 = true;
          ImuSampleRecord s;
          s.device_time_ns = p.t.device_ns;
          if constexpr (std::is_same_v<T, base::core::GyroSample>) {
            s.sensor = ImuSensor::gyro;
            s.value = {p.omega_B_rad_s.x(), p.omega_B_rad_s.y(), p.omega_B_rad_s.z()};
          } else if constexpr (std::is_same_v<T, base::core::AccelSample>) {
            s.sensor = ImuSensor::accel;
            s.value = {p.f_B_m_s2.x(), p.f_B_m_s2.y(), p.f_B_m_s2.z()};
          } else {
            s.sensor = ImuSensor::mag;
            s.value = {p.m_B_uT.x(), p.m_B_uT.y(), p.m_B_uT.z()};
          }
          b.samples.push_back(s);
          return b;
        }
      },
      payload);
}

void append_device_messages(Packet&& packet, const std::string& device, std::int64_t host_ns,
                            std::vector<base::core::DeviceMessage>& out) {
  std::visit(
      [&](auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, Hello>) {
          base::core::DeviceHello h;
          h.t = {p.device_time_ns, host_ns};
          h.kind = std::move(p.kind);
          h.make = std::move(p.make);
          h.model = std::move(p.model);
          h.serial = std::move(p.serial);
          h.platform = std::move(p.platform);
          h.config_json = p.config_json.empty() ? std::string("{}") : std::move(p.config_json);
          out.push_back(base::core::DeviceMessage{device, std::move(h)});
        } else if constexpr (std::is_same_v<T, ImuBatch>) {
          for (const auto& s : p.samples) {
            const base::core::SampleTime t{s.device_time_ns, host_ns};
            const Eigen::Vector3d v(s.value[0], s.value[1], s.value[2]);
            switch (s.sensor) {
            case ImuSensor::gyro: out.push_back(base::core::DeviceMessage{device, base::core::GyroSample{t, v}}); break;
            case ImuSensor::accel: out.push_back(base::core::DeviceMessage{device, base::core::AccelSample{t, v}}); break;
            case ImuSensor::mag: out.push_back(base::core::DeviceMessage{device, base::core::MagSample{t, v}}); break;
            }
          }
        } else if constexpr (std::is_same_v<T, GnssFixRecord>) {
          base::core::GnssFix g;
          g.t = {p.device_time_ns, host_ns};
          g.lat_deg = p.lat_deg;
          g.lon_deg = p.lon_deg;
          g.h_ellipsoid_m = p.h_ellipsoid_m;
          g.horizontal_accuracy_m = p.horizontal_accuracy_m;
          g.vertical_accuracy_m = p.vertical_accuracy_m;
          if (p.has_velocity) {
            g.velocity_enu_m_s = Eigen::Vector3d(p.velocity_enu_m_s[0], p.velocity_enu_m_s[1], p.velocity_enu_m_s[2]);
            g.speed_accuracy_m_s = p.speed_accuracy_m_s;
          }
          out.push_back(base::core::DeviceMessage{device, std::move(g)});
        } else if constexpr (std::is_same_v<T, CameraFrameRecord>) {
          base::core::CameraFrame f;
          f.timing.frame_id = p.frame_number;
          f.timing.exposure_start = {p.exposure_start_device_ns, host_ns};
          f.timing.exposure_ns = p.exposure_ns;
          f.encoding = p.encoding == ImageEncoding::png ? "png" : "jpeg";
          f.width_px = static_cast<int>(p.width_px);
          f.height_px = static_cast<int>(p.height_px);
          if (p.has_intrinsics) {
            f.fx_px = p.fx_px;
            f.fy_px = p.fy_px;
            f.cx_px = p.cx_px;
            f.cy_px = p.cy_px;
          }
          f.data = std::move(p.image);
          out.push_back(base::core::DeviceMessage{device, std::move(f)});
        }
      },
      packet);
}

} // namespace ave::devices::framing
