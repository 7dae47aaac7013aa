#pragma once
// Packets of every type and hand-made frames for the framing tests.
#include "devices/framing/framing_decoder.hpp"
#include "devices/framing/framing_protocol.hpp"

#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ave::devices::framing::test {

inline Hello sample_hello(const std::string& serial = "R58N12ABCDE") {
  Hello h;
  h.device_time_ns = 123'456'789'000;
  h.kind = "phone";
  h.make = "samsung";
  h.model = "SM-G991B";
  h.serial = serial;
  h.platform = "android";
  h.config_json = R"({"camera":{"R_B_C":[1,0,0,0,-1,0,0,0,-1]}})";
  h.auth_token = "";
  return h;
}

// f32 batches use values exactly representable as float so the round trip is bit-exact.
inline ImuBatch sample_imu(std::int64_t t0_ns, int n, bool f64) {
  ImuBatch b;
  b.f64 = f64;
  for (int i = 0; i < n; ++i) {
    ImuSampleRecord s;
    s.sensor = static_cast<ImuSensor>(1 + i % 3);
    s.device_time_ns = t0_ns + i * 2'500'000LL;
    const double k = i + 1;
    if (f64) s.value = {0.1 * k, -9.80665 + 1e-9 * k, 45.123456789 / k};
    else s.value = {0.125 * k, -9.75 + 0.0625 * k, 48.5 / 8.0 + k};
    b.samples.push_back(s);
  }
  return b;
}

inline GnssFixRecord sample_gnss(bool velocity) {
  GnssFixRecord g;
  g.device_time_ns = 200'000'000'000;
  g.utc_ns = 1'717'000'000'123'456'789;
  g.lat_deg = 48.858370123456;
  g.lon_deg = 2.294481234567;
  g.h_ellipsoid_m = 80.25;
  g.horizontal_accuracy_m = 3.5;
  g.vertical_accuracy_m = 5.25;
  if (velocity) {
    g.has_velocity = true;
    g.velocity_enu_m_s = {1.25, -0.5, 0.01};
    g.speed_accuracy_m_s = 0.3;
  }
  return g;
}

// n bytes (>= 64) shaped as a baseline JPEG of width x height: SOI, a frame header, a scan
// header, pseudo-random scan data and EOI; what the protocol's image check reads is all real.
inline std::vector<std::uint8_t> fake_jpeg(std::size_t n, std::uint8_t seed = 7, std::uint16_t width = 1920,
                                           std::uint16_t height = 1080) {
  std::vector<std::uint8_t> v(std::max<std::size_t>(n, 64));
  std::uint32_t x = seed * 2654435761U + 1;
  for (auto& b : v) {
    x = x * 1664525U + 1013904223U;
    b = static_cast<std::uint8_t>(x >> 24);
    if (b == 0x41) b = 0x42;  // no accidental magic starts inside test images
    if (b == 0xFF) b = 0xFE;  // scan data without markers
  }
  const std::uint8_t head[] = {0xFF, 0xD8,                                                    // SOI
                               0xFF, 0xC0, 0x00, 0x11, 0x08, static_cast<std::uint8_t>(height >> 8),
                               static_cast<std::uint8_t>(height), static_cast<std::uint8_t>(width >> 8),
                               static_cast<std::uint8_t>(width), 0x03, 0x01, 0x22, 0x00, 0x02, 0x11, 0x01, 0x03,
                               0x11, 0x01,                                                    // SOF0
                               0xFF, 0xDA, 0x00, 0x0C, 0x03, 0x01, 0x00, 0x02, 0x11, 0x03, 0x11, 0x00, 0x3F, 0x00};  // SOS
  std::copy(std::begin(head), std::end(head), v.begin());
  v[v.size() - 2] = 0xFF;
  v[v.size() - 1] = 0xD9;  // EOI
  return v;
}

// n bytes (>= 64) shaped as a PNG of width x height: signature, IHDR, one IDAT of pseudo-random
// bytes, IEND, every chunk with its CRC.
inline std::vector<std::uint8_t> fake_png(std::size_t n, std::uint8_t seed, std::uint32_t width, std::uint32_t height) {
  std::vector<std::uint8_t> v{0x89, 0x50, 0x4E, 0x47, 0x0D, 0x0A, 0x1A, 0x0A};
  const auto chunk = [&v](const char* type, const std::vector<std::uint8_t>& data) {
    for (int i = 3; i >= 0; --i) v.push_back(static_cast<std::uint8_t>(data.size() >> (8 * i)));
    const std::size_t start = v.size();
    v.insert(v.end(), type, type + 4);
    v.insert(v.end(), data.begin(), data.end());
    const auto crc = static_cast<std::uint32_t>(crc32(0L, v.data() + start, static_cast<uInt>(v.size() - start)));
    for (int i = 3; i >= 0; --i) v.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
  };
  std::vector<std::uint8_t> ihdr;
  for (const std::uint32_t x : {width, height})
    for (int i = 3; i >= 0; --i) ihdr.push_back(static_cast<std::uint8_t>(x >> (8 * i)));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});
  chunk("IHDR", ihdr);
  std::vector<std::uint8_t> idat = fake_jpeg(std::max<std::size_t>(n, 64) - 8 - 25 - 12 - 12, seed);
  chunk("IDAT", idat);
  chunk("IEND", {});
  return v;
}

inline CameraFrameRecord sample_frame(std::uint64_t number, std::size_t bytes, bool intrinsics) {
  CameraFrameRecord f;
  f.exposure_start_device_ns = 300'000'000'000 + static_cast<std::int64_t>(number) * 33'333'333;
  f.exposure_ns = 8'000'000;
  f.frame_number = number;
  f.width_px = 1920;
  f.height_px = 1080;
  f.encoding = ImageEncoding::jpeg;
  if (intrinsics) {
    f.has_intrinsics = true;
    f.fx_px = 1500.5;
    f.fy_px = 1501.25;
    f.cx_px = 960.125;
    f.cy_px = 540.0625;
  }
  f.image = fake_jpeg(bytes, static_cast<std::uint8_t>(number));
  return f;
}

// A packet with valid CRCs around any header fields and payload (for malformed-content tests).
inline std::vector<std::uint8_t> frame_raw(std::uint8_t type, std::uint16_t flags, std::uint32_t seq,
                                           std::span<const std::uint8_t> payload, std::uint8_t version = 1) {
  std::vector<std::uint8_t> out{0x41, 0x56, 0x45, 0x50, version, type};
  auto put = [&](std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  };
  put(flags, 2);
  put(seq, 4);
  put(payload.size(), 4);
  put(crc32c(std::span<const std::uint8_t>(out.data(), 16)), 4);
  out.insert(out.end(), payload.begin(), payload.end());
  put(crc32c(out), 4);
  return out;
}

// The payload bytes of an encoded packet.
inline std::vector<std::uint8_t> payload_of(const std::vector<std::uint8_t>& packet) {
  return {packet.begin() + header_bytes, packet.end() - trailer_bytes};
}

inline std::vector<DecodedPacket> decode_all(StreamDecoder& d, std::span<const std::uint8_t> bytes, std::int64_t host_ns = 1) {
  d.push(bytes, host_ns);
  std::vector<DecodedPacket> out;
  while (auto p = d.pop_packet()) out.push_back(std::move(*p));
  return out;
}

} // namespace ave::devices::framing::test
