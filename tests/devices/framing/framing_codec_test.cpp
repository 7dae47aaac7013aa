// The codec of AVE's framed device protocol: CRC-32C, bit-exact round trips of every message
// type, the worked example of docs/PROTOCOL.md, device-message conversion, sequence numbers,
// limits and rejection reasons.
#include "framing_test_util.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace ave::devices::framing {
namespace {

using namespace test;

std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

Packet round_trip(const Packet& p, std::uint32_t seq = 41) {
  const auto bytes = encode_packet(p, seq);
  StreamDecoder d("test:rt");
  auto got = decode_all(d, bytes);
  EXPECT_EQ(got.size(), 1U) << message_type_name(static_cast<std::uint8_t>(message_type(p)));
  EXPECT_EQ(d.counters().rejected_packets(), 0U);
  EXPECT_EQ(d.buffered_bytes(), 0U);
  if (got.empty()) return Heartbeat{};
  EXPECT_EQ(got[0].sequence, seq);
  // Re-encoding what was decoded gives the same bytes: nothing was lost or rounded.
  EXPECT_EQ(encode_packet(got[0].packet, seq), bytes);
  return got[0].packet;
}

TEST(FramingCrc, StandardCheckValue) {
  EXPECT_EQ(crc32c(bytes_of("123456789")), 0xE3069283U);
  EXPECT_EQ(crc32c({}), 0U);
  // Continuation equals one pass, across the 8-byte slicing boundary too.
  const auto all = bytes_of("The quick brown fox jumps over the lazy dog, 0123456789");
  for (std::size_t cut = 0; cut <= all.size(); ++cut) {
    const std::span<const std::uint8_t> s(all);
    EXPECT_EQ(crc32c(s.subspan(cut), crc32c(s.first(cut))), crc32c(s)) << cut;
  }
  // 32 bytes of zeros and of 0xFF: the iSCSI test vectors (RFC 3720 B.4).
  EXPECT_EQ(crc32c(std::vector<std::uint8_t>(32, 0x00)), 0x8A9136AAU);
  EXPECT_EQ(crc32c(std::vector<std::uint8_t>(32, 0xFF)), 0x62A8AB43U);
}

TEST(FramingCodec, RoundTripEveryTypeBitExact) {
  Hello h = sample_hello();
  h.auth_token = "s3cret-token-0123456789";
  EXPECT_EQ(std::get<Hello>(round_trip(h)), h);
  Hello empty;  // empty strings and config
  empty.serial = "";
  EXPECT_EQ(std::get<Hello>(round_trip(empty)), empty);

  for (const bool f64 : {false, true}) {
    const ImuBatch b = sample_imu(5'000'000'000, 37, f64);
    EXPECT_EQ(std::get<ImuBatch>(round_trip(b)), b) << f64;
  }
  ImuBatch extremes;
  extremes.f64 = true;
  extremes.samples.push_back({ImuSensor::gyro, base::core::max_device_time_ns,  // the latest time a message may carry
                              {std::numeric_limits<double>::denorm_min(), -0.0, max_abs_gyro_rad_s}});
  extremes.samples.push_back({ImuSensor::mag, 0, {-max_abs_mag_uT, 1e-300, std::nextafter(1.0, 2.0)}});
  const auto back = std::get<ImuBatch>(round_trip(extremes));
  EXPECT_EQ(std::bit_cast<std::uint64_t>(back.samples[0].value[1]), std::bit_cast<std::uint64_t>(-0.0));
  EXPECT_EQ(back, extremes);

  for (const bool v : {false, true}) {
    const auto g = sample_gnss(v);
    EXPECT_EQ(std::get<GnssFixRecord>(round_trip(g)), g);
  }
  for (const bool k : {false, true}) {
    const auto f = sample_frame(12, 5000, k);
    EXPECT_EQ(std::get<CameraFrameRecord>(round_trip(f)), f);
  }
  CameraFrameRecord png = sample_frame(3, 100, false);
  png.encoding = ImageEncoding::png;
  png.image = fake_png(100, 3, png.width_px, png.height_px);
  EXPECT_EQ(std::get<CameraFrameRecord>(round_trip(png)), png);

  EXPECT_EQ(std::get<Heartbeat>(round_trip(Heartbeat{987654321})), Heartbeat{987654321});
  HelloAck ack{1, HelloStatus::accepted, 55'000'000'000, "R58N12ABCDE", "welcome"};
  EXPECT_EQ(std::get<HelloAck>(round_trip(ack)), ack);
  StreamRequest rq{200, 200, 50, 1, 30, 1920, 1080, 85};
  EXPECT_EQ(std::get<StreamRequest>(round_trip(rq)), rq);
}

TEST(FramingCodec, MaximumSizesRoundTrip) {
  ImuBatch big = sample_imu(0, static_cast<int>(max_imu_batch_samples), true);
  EXPECT_EQ(std::get<ImuBatch>(round_trip(big)), big);
  CameraFrameRecord f = sample_frame(1, base::core::max_frame_bytes, true);
  EXPECT_EQ(std::get<CameraFrameRecord>(round_trip(f)), f);
  Hello h = sample_hello(std::string(base::core::max_device_id_bytes, 'S'));
  h.make = std::string(max_message_text_bytes, 'm');
  h.config_json = "{\"pad\":\"" + std::string(base::core::max_device_config_bytes - 10, 'x') + "\"}";
  ASSERT_EQ(h.config_json.size(), base::core::max_device_config_bytes);
  h.auth_token = std::string(max_token_bytes, 't');
  EXPECT_EQ(std::get<Hello>(round_trip(h)), h);
}

TEST(FramingCodec, AnySplitOfTheStreamDecodesTheSame) {
  std::vector<std::uint8_t> stream;
  Encoder enc;
  const std::vector<Packet> sent{sample_hello(), sample_imu(0, 5, false), sample_gnss(true), sample_frame(1, 300, true),
                                 Heartbeat{5}, sample_imu(1000, 3, true)};
  for (const auto& p : sent) enc.encode(p, stream);
  for (std::size_t chunk : {1U, 2U, 3U, 7U, 19U, 64U, 4096U}) {
    StreamDecoder d("test:split");
    std::vector<DecodedPacket> got;
    for (std::size_t off = 0; off < stream.size(); off += chunk) {
      const std::size_t n = std::min(chunk, stream.size() - off);
      d.push(std::span<const std::uint8_t>(stream).subspan(off, n), static_cast<std::int64_t>(off));
      while (auto p = d.pop_packet()) got.push_back(std::move(*p));
    }
    ASSERT_EQ(got.size(), sent.size()) << chunk;
    for (std::size_t i = 0; i < sent.size(); ++i) {
      EXPECT_EQ(got[i].packet, sent[i]) << chunk << " #" << i;
      EXPECT_EQ(got[i].sequence, i);
    }
    EXPECT_EQ(d.counters().packets_accepted, sent.size());
    EXPECT_EQ(d.counters().bytes_skipped, 0U);
    EXPECT_EQ(d.counters().sequence_gaps, 0U);
  }
}

// The worked example in docs/PROTOCOL.md is exactly what the encoder writes.
TEST(FramingCodec, ProtocolDocExampleMatchesEncoder) {
  std::ifstream in(AVE_PROTOCOL_DOC);
  ASSERT_TRUE(in) << AVE_PROTOCOL_DOC;
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const std::string begin_mark = "<!-- example-packet:begin -->";
  const auto b = doc.find(begin_mark);
  const auto e = doc.find("<!-- example-packet:end -->");
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  // Hex pairs of the block; each line is "offset: bytes  | comment", so only the part between
  // ':' and '|' counts.
  std::vector<std::uint8_t> doc_bytes;
  std::istringstream block(doc.substr(b + begin_mark.size(), e - b - begin_mark.size()));
  for (std::string line; std::getline(block, line);) {
    const auto colon = line.find(':');
    const auto bar = line.find('|');
    if (colon == std::string::npos || bar == std::string::npos || bar < colon) continue;
    std::istringstream hex(line.substr(colon + 1, bar - colon - 1));
    for (std::string tok; hex >> tok;) doc_bytes.push_back(static_cast<std::uint8_t>(std::stoul(tok, nullptr, 16)));
  }
  ImuBatch example;
  example.f64 = false;
  example.samples.push_back({ImuSensor::gyro, 1'000'000'000, {0.5, -0.25, 1.0}});
  const auto encoded = encode_packet(example, 7);
  EXPECT_EQ(doc_bytes, encoded);
  EXPECT_EQ(encoded.size(), 47U);
}

TEST(FramingCodec, DeviceMessagesCarryHostTimeAndDeviceId) {
  Encoder enc;
  std::vector<std::uint8_t> before, after;
  enc.encode(sample_imu(10, 2, true), before);
  enc.encode(sample_hello("PIXEL7-XYZ"), after);
  enc.encode(sample_imu(20, 3, false), after);
  enc.encode(sample_gnss(true), after);
  enc.encode(sample_frame(4, 64, true), after);
  enc.encode(Heartbeat{1}, after);
  StreamDecoder d("tcp:127.0.0.1:5555");
  d.push(before, 111);
  std::vector<base::core::DeviceMessage> got;
  while (auto m = d.pop()) got.push_back(std::move(*m));
  d.push(after, 222);
  while (auto m = d.pop()) got.push_back(std::move(*m));
  ASSERT_EQ(got.size(), 2U + 1 + 3 + 1 + 1);
  EXPECT_EQ(got[0].device, "tcp:127.0.0.1:5555");  // no HELLO yet: the fallback id
  EXPECT_EQ(base::core::host_time_ns(got[0].payload), 111);
  EXPECT_TRUE(std::holds_alternative<base::core::GyroSample>(got[0].payload));
  EXPECT_TRUE(std::holds_alternative<base::core::AccelSample>(got[1].payload));
  EXPECT_EQ(std::get<base::core::AccelSample>(got[1].payload).t.device_ns, 10 + 2'500'000);
  const auto& hello = std::get<base::core::DeviceHello>(got[2].payload);
  EXPECT_EQ(got[2].device, "PIXEL7-XYZ");
  EXPECT_EQ(hello.serial, "PIXEL7-XYZ");
  EXPECT_EQ(hello.t.host_ns, 222);
  EXPECT_EQ(hello.t.device_ns, 123'456'789'000);
  for (std::size_t i = 2; i < got.size(); ++i) {
    EXPECT_EQ(got[i].device, "PIXEL7-XYZ");
    EXPECT_EQ(base::core::host_time_ns(got[i].payload), 222);
  }
  const auto& mag = std::get<base::core::MagSample>(got[5].payload);
  EXPECT_EQ(mag.m_B_uT.z(), 48.5 / 8.0 + 3);
  const auto& fix = std::get<base::core::GnssFix>(got[6].payload);
  ASSERT_TRUE(fix.velocity_enu_m_s.has_value());
  EXPECT_EQ(fix.velocity_enu_m_s->x(), 1.25);
  EXPECT_EQ(fix.lat_deg, 48.858370123456);
  const auto& frame = std::get<base::core::CameraFrame>(got[7].payload);
  EXPECT_EQ(frame.timing.frame_id, 4U);
  EXPECT_EQ(frame.timing.exposure_start.host_ns, 222);
  EXPECT_EQ(frame.encoding, "jpeg");
  EXPECT_EQ(frame.width_px, 1920);
  EXPECT_EQ(frame.fx_px, 1500.5);
  EXPECT_EQ(frame.data.size(), 64U);
  EXPECT_EQ(d.counters().messages_out, got.size());
  // A HELLO without a serial goes back to the fallback id.
  d.push(encode_packet(sample_hello(""), 9), 333);
  auto m = d.pop();
  ASSERT_TRUE(m);
  EXPECT_EQ(m->device, "tcp:127.0.0.1:5555");
  EXPECT_EQ(std::get<base::core::DeviceHello>(m->payload).config_json, sample_hello().config_json);
}

TEST(FramingCodec, ToPacketFromDeviceMessagesRoundTrips) {
  base::core::GnssFix fix;
  fix.t.device_ns = 77;
  fix.lat_deg = -33.5;
  fix.lon_deg = 151.25;
  fix.h_ellipsoid_m = 12;
  fix.horizontal_accuracy_m = 4;
  fix.vertical_accuracy_m = 6;
  fix.velocity_enu_m_s = Eigen::Vector3d(1, 2, 3);
  fix.speed_accuracy_m_s = 0.5;
  base::core::CameraFrame frame;
  frame.timing.frame_id = 9;
  frame.timing.exposure_start.device_ns = 1000;
  frame.timing.exposure_ns = 20;
  frame.width_px = 640;
  frame.height_px = 480;
  frame.data = fake_jpeg(50, 7, 640, 480);
  base::core::DeviceHello hello;
  hello.kind = "rig";
  hello.serial = "rig-01";
  hello.platform = "rig";
  hello.make = "AVE";
  const std::vector<base::core::DevicePayload> payloads{hello,
                                            base::core::GyroSample{{5, 0}, Eigen::Vector3d(0.1, 0.2, 0.3)},
                                            base::core::AccelSample{{6, 0}, Eigen::Vector3d(0, 0, 9.81)},
                                            base::core::MagSample{{7, 0}, Eigen::Vector3d(20, -5, 40)},
                                            fix,
                                            frame};
  std::vector<std::uint8_t> stream;
  Encoder enc;
  for (const auto& p : payloads) {
    const Packet packet = to_packet(p);
    EXPECT_FALSE(packet_problem(packet)) << *packet_problem(packet);
    enc.encode(packet, stream);
  }
  StreamDecoder d("usb:1-2");
  d.push(stream, 0);
  std::vector<base::core::DeviceMessage> got;
  while (auto m = d.pop()) got.push_back(std::move(*m));
  ASSERT_EQ(got.size(), payloads.size());
  EXPECT_EQ(std::get<base::core::GyroSample>(got[1].payload).omega_B_rad_s, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(std::get<base::core::AccelSample>(got[2].payload).f_B_m_s2, Eigen::Vector3d(0, 0, 9.81));
  EXPECT_EQ(std::get<base::core::MagSample>(got[3].payload).t.device_ns, 7);
  EXPECT_EQ(*std::get<base::core::GnssFix>(got[4].payload).velocity_enu_m_s, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(std::get<base::core::CameraFrame>(got[5].payload).data, frame.data);
  EXPECT_EQ(std::get<base::core::CameraFrame>(got[5].payload).fx_px, 0.0);  // unknown stays unknown
  EXPECT_EQ(got[5].device, "rig-01");
  frame.encoding = "heic";
  EXPECT_THROW(to_packet(frame), std::invalid_argument);
}

TEST(FramingCodec, SequenceGapsResetsAndWrap) {
  std::vector<std::uint8_t> s;
  for (std::uint32_t seq : {0U, 1U, 2U, 5U, 6U, 100U}) encode_packet(Heartbeat{seq}, seq, s);
  encode_packet(Heartbeat{}, 50, s);  // backwards: a restart, no loss counted
  encode_packet(Heartbeat{}, 51, s);
  encode_packet(sample_hello(), 0, s);  // a HELLO starts a new baseline
  encode_packet(Heartbeat{}, 1, s);
  encode_packet(Heartbeat{}, 0xFFFFFFFFU, s);  // from 1, more than 2^31 ahead: a restart
  encode_packet(Heartbeat{}, 0, s);            // wraps to 0: no gap
  StreamDecoder d("t:seq");
  const auto got = decode_all(d, s);
  EXPECT_EQ(got.size(), 12U);
  EXPECT_EQ(d.counters().sequence_gaps, 2U + 93U);
  EXPECT_EQ(d.counters().sequence_resets, 2U);
}

TEST(FramingCodec, OversizeLengthRejectedWithoutAllocation) {
  // A header announcing a 4 GiB payload, with a valid header CRC: rejected on sight.
  std::vector<std::uint8_t> h = frame_raw(0x04, 0, 3, {});
  for (int i = 0; i < 4; ++i) h[12 + i] = 0xFF;
  const std::uint32_t hc = crc32c(std::span<const std::uint8_t>(h.data(), 16));
  for (int i = 0; i < 4; ++i) h[16 + i] = static_cast<std::uint8_t>(hc >> (8 * i));
  h.resize(header_bytes);
  StreamDecoder d("t:oversize");
  d.push(h, 0);
  EXPECT_EQ(d.counters().oversize_length, 1U);
  EXPECT_LT(d.buffer_capacity(), 1024U);
  EXPECT_LT(d.buffered_bytes(), 4U);  // not waiting for the announced bytes
  // A heartbeat announcing 9 bytes (its payload is 8) is rejected the same way.
  const std::vector<std::uint8_t> nine(9, 0);
  d.push(frame_raw(0x05, 0, 4, nine), 0);
  EXPECT_EQ(d.counters().oversize_length, 2U);
  // And a following good packet still decodes.
  d.push(encode_packet(Heartbeat{1}, 5), 0);
  EXPECT_TRUE(d.pop_packet().has_value());
}

TEST(FramingCodec, BufferStaysBoundedUnderHugeAndGarbageInput) {
  StreamDecoder d("t:bounded", 64 * 1024);
  // 40 MiB of garbage that keeps starting magics: never more than a chunk buffered.
  std::vector<std::uint8_t> junk(40U << 20);
  for (std::size_t i = 0; i < junk.size(); ++i) junk[i] = packet_magic[i % 5 == 4 ? 0 : i % 5];
  d.push(junk, 0);
  EXPECT_LE(d.buffer_capacity(), d.max_buffer_bytes());
  EXPECT_LE(d.buffered_bytes(), 64U * 1024U);
  // A max-size frame pushed in one span: the buffer never passes one packet plus one chunk.
  const auto big = encode_packet(sample_frame(1, base::core::max_frame_bytes, false), 1);
  d.push(big, 0);
  EXPECT_LE(d.buffer_capacity(), d.max_buffer_bytes());
  auto p = d.pop_packet();
  ASSERT_TRUE(p);
  EXPECT_EQ(std::get<CameraFrameRecord>(p->packet).image.size(), base::core::max_frame_bytes);
  // ...and gives the memory back once the frame is out.
  d.push(encode_packet(Heartbeat{}, 2), 0);
  EXPECT_LE(d.buffer_capacity(), 4U * 64U * 1024U);
}

struct RejectCase {
  const char* name;
  std::vector<std::uint8_t> bytes;
  std::uint64_t DecoderCounters::*counter;
};

TEST(FramingCodec, RejectionsAreCountedByReasonAndTheStreamGoesOn) {
  const auto hb = payload_of(encode_packet(Heartbeat{42}, 0));
  auto cam = [](auto mutate) {
    CameraFrameRecord f = sample_frame(1, 32, true);
    auto payload = payload_of(encode_packet(f, 0));
    mutate(payload);
    return frame_raw(0x04, 0, 0, payload);
  };
  auto hello = [](auto mutate) {
    Hello h = sample_hello();
    mutate(h);
    return encode_packet(h, 0);
  };
  auto gnss = [](auto mutate) {
    GnssFixRecord g = sample_gnss(true);
    mutate(g);
    return encode_packet(g, 0);
  };
  auto corrupt_crc = encode_packet(Heartbeat{1}, 0);
  corrupt_crc[21] ^= 0x10;
  auto corrupt_header = encode_packet(Heartbeat{1}, 0);
  corrupt_header[9] ^= 0x01;
  std::vector<std::uint8_t> short_hb(hb.begin(), hb.begin() + 4);
  std::vector<std::uint8_t> long_ack = payload_of(encode_packet(HelloAck{}, 0));
  long_ack.push_back(0);
  std::vector<RejectCase> cases{
      {"payload crc", corrupt_crc, &DecoderCounters::payload_crc_errors},
      {"header crc", corrupt_header, &DecoderCounters::header_crc_errors},
      {"version 2", frame_raw(0x05, 0, 0, hb, 2), &DecoderCounters::bad_version},
      {"unknown type", frame_raw(0x33, 0, 0, hb), &DecoderCounters::unknown_type},
      {"flags on heartbeat", frame_raw(0x05, 0x0001, 0, hb), &DecoderCounters::bad_flags},
      {"imu reserved flag", frame_raw(0x02, 0x0002, 0, payload_of(encode_packet(sample_imu(0, 1, false), 0))),
       &DecoderCounters::bad_flags},
      {"truncated heartbeat", frame_raw(0x05, 0, 0, short_hb), &DecoderCounters::truncated_payload},
      {"trailing ack", frame_raw(0x81, 0, 0, long_ack), &DecoderCounters::trailing_bytes},
      {"imu count 0", frame_raw(0x02, 0, 0, std::vector<std::uint8_t>{0, 0}), &DecoderCounters::bad_dimensions},
      {"imu count says 3, has 2",
       [] {
         auto p = payload_of(encode_packet(sample_imu(0, 2, false), 0));
         p[0] = 3;
         return frame_raw(0x02, 0, 0, p);
       }(),
       &DecoderCounters::truncated_payload},
      {"width 0", cam([](auto& p) { p[24] = p[25] = p[26] = p[27] = 0; }), &DecoderCounters::bad_dimensions},
      {"height 20000", cam([](auto& p) { p[28] = 0x20; p[29] = 0x4E; }), &DecoderCounters::bad_dimensions},
      {"encoding 9", cam([](auto& p) { p[32] = 9; }), &DecoderCounters::bad_image},
      {"not a jpeg", cam([](auto& p) { p[72] = 0; }), &DecoderCounters::bad_image},
      {"image length > payload", cam([](auto& p) { p[68] += 1; }), &DecoderCounters::truncated_payload},
      {"image length < payload", cam([](auto& p) { p[68] -= 1; }), &DecoderCounters::trailing_bytes},
      {"nan fx", cam([](auto& p) { p[36 + 6] = 0xF8; p[36 + 7] = 0x7F; }), &DecoderCounters::non_finite},
      {"camera reserved", cam([](auto& p) { p[34] = 1; }), &DecoderCounters::bad_flags},
      {"serial with a space", hello([](Hello& h) { h.serial = "my phone"; }), &DecoderCounters::bad_text},
      {"platform windows", hello([](Hello& h) { h.platform = "windows"; }), &DecoderCounters::bad_text},
      {"kind toaster", hello([](Hello& h) { h.kind = "toaster"; }), &DecoderCounters::bad_text},
      {"config not json", hello([](Hello& h) { h.config_json = "{nope"; }), &DecoderCounters::bad_text},
      {"config an array", hello([](Hello& h) { h.config_json = "[1,2]"; }), &DecoderCounters::bad_text},
      {"make not utf-8", hello([](Hello& h) { h.make = "\xC3\x28"; }), &DecoderCounters::bad_text},
      {"model control char", hello([](Hello& h) { h.model = "a\nb"; }), &DecoderCounters::bad_text},
      {"hello version 9", hello([](Hello& h) { h.protocol_version = 9; }), &DecoderCounters::out_of_range},
      {"lat 91", gnss([](GnssFixRecord& g) { g.lat_deg = 91; }), &DecoderCounters::out_of_range},
      // Issue 14, case 8: times near INT64_MAX would overflow any sum with an exposure or window.
      {"fix time past 2^62", gnss([](GnssFixRecord& g) { g.device_time_ns = std::numeric_limits<std::int64_t>::max(); }),
       &DecoderCounters::out_of_range},
      {"config nested 40 deep",
       hello([](Hello& h) { h.config_json = "{\"a\":" + std::string(40, '[') + std::string(40, ']') + "}"; }),
       &DecoderCounters::bad_text},
      {"hacc 0", gnss([](GnssFixRecord& g) { g.horizontal_accuracy_m = 0; }), &DecoderCounters::out_of_range},
      {"lon inf", gnss([](GnssFixRecord& g) { g.lon_deg = INFINITY; }), &DecoderCounters::non_finite},
      {"velocity nan", gnss([](GnssFixRecord& g) { g.velocity_enu_m_s[1] = NAN; }), &DecoderCounters::non_finite},
      {"stream request nan", encode_packet(StreamRequest{NAN, 0, 0, 0, 0, 0, 0, 0}, 0), &DecoderCounters::non_finite},
      {"ack status 77",
       [] {
         auto p = payload_of(encode_packet(HelloAck{}, 0));
         p[2] = 77;
         return frame_raw(0x81, 0, 0, p);
       }(),
       &DecoderCounters::out_of_range},
  };
  for (const auto& c : cases) {
    StreamDecoder d("t:reject");
    std::vector<std::uint8_t> s = c.bytes;
    encode_packet(Heartbeat{99}, 1, s);  // the stream goes on after the bad packet
    const auto got = decode_all(d, s);
    EXPECT_EQ(d.counters().*(c.counter), 1U) << c.name;
    const bool counted_as_packet = c.counter != &DecoderCounters::non_finite && c.counter != &DecoderCounters::out_of_range;
    if (counted_as_packet) {
      EXPECT_EQ(d.counters().rejected_packets(), 1U) << c.name;
    }
    ASSERT_EQ(got.size(), 1U) << c.name;
    EXPECT_EQ(std::get<Heartbeat>(got[0].packet).sender_time_ns, 99) << c.name;
  }
}

TEST(FramingCodec, BadImuSamplesAreDroppedOneByOne) {
  ImuBatch b = sample_imu(0, 6, true);
  b.samples[1].value[0] = NAN;
  b.samples[2].value[2] = INFINITY;
  b.samples[3].sensor = ImuSensor::gyro;
  b.samples[3].value[1] = 1500;  // over max_abs_gyro_rad_s
  b.samples[4].device_time_ns = -5;
  auto payload = payload_of(encode_packet(b, 0));
  payload[2 + 5 * 33] = 9;  // sample 5: unknown sensor
  StreamDecoder d("t:imu");
  const auto got = decode_all(d, frame_raw(0x02, flag_imu_f64, 0, payload));
  ASSERT_EQ(got.size(), 1U);
  const auto& kept = std::get<ImuBatch>(got[0].packet).samples;
  ASSERT_EQ(kept.size(), 1U);
  EXPECT_EQ(kept[0], b.samples[0]);
  EXPECT_EQ(d.counters().non_finite, 2U);
  EXPECT_EQ(d.counters().out_of_range, 2U);
  EXPECT_EQ(d.counters().unknown_sensor, 1U);
  EXPECT_TRUE(packet_problem(b).has_value());
  EXPECT_NE(packet_problem(b)->find("sample 1"), std::string::npos);
  // A batch whose every sample is bad yields nothing (no empty batch), and the stream goes on.
  ImuBatch all_bad = sample_imu(0, 3, false);
  for (auto& smp : all_bad.samples) smp.value[0] = NAN;
  std::vector<std::uint8_t> s2 = encode_packet(all_bad, 1);
  encode_packet(Heartbeat{3}, 2, s2);
  StreamDecoder d2("t:imu2");
  const auto got2 = decode_all(d2, s2);
  ASSERT_EQ(got2.size(), 1U);
  EXPECT_TRUE(std::holds_alternative<Heartbeat>(got2[0].packet));
  EXPECT_EQ(d2.counters().non_finite, 3U);
  EXPECT_EQ(d2.counters().rejected_packets(), 0U);
}

TEST(FramingCodec, EncoderEnforcesWireLimits) {
  std::vector<std::uint8_t> out{1, 2, 3};
  EXPECT_THROW(encode_packet(ImuBatch{}, 0, out), std::invalid_argument);
  EXPECT_THROW(encode_packet(sample_imu(0, static_cast<int>(max_imu_batch_samples) + 1, false), 0, out),
               std::invalid_argument);
  CameraFrameRecord f = sample_frame(1, 10, false);
  f.image.resize(base::core::max_frame_bytes + 1);
  EXPECT_THROW(encode_packet(f, 0, out), std::invalid_argument);
  f.image.clear();
  EXPECT_THROW(encode_packet(f, 0, out), std::invalid_argument);
  Hello h = sample_hello(std::string(base::core::max_device_id_bytes + 1, 'x'));
  EXPECT_THROW(encode_packet(h, 0, out), std::invalid_argument);
  h = sample_hello();
  h.auth_token = std::string(max_token_bytes + 1, 't');
  EXPECT_THROW(encode_packet(h, 0, out), std::invalid_argument);
  EXPECT_EQ(out, (std::vector<std::uint8_t>{1, 2, 3}));  // nothing half-written
  EXPECT_THROW(StreamDecoder(""), std::invalid_argument);
}

TEST(FramingCodec, PacketProblemNamesTheField) {
  EXPECT_FALSE(packet_problem(sample_hello()));
  GnssFixRecord g = sample_gnss(false);
  g.vertical_accuracy_m = -1;
  ASSERT_TRUE(packet_problem(g));
  EXPECT_EQ(*packet_problem(g), "gnss_fix.vertical_accuracy_m");
  CameraFrameRecord f = sample_frame(1, 10, true);
  f.cx_px = -5000;
  EXPECT_EQ(*packet_problem(f), "camera_frame.intrinsics");
}

} // namespace
} // namespace ave::devices::framing

namespace ave::devices::framing {
namespace {

// Found by framing_fuzz: without velocity, the velocity fields are "sent and ignored"; bytes a
// device puts there (a NaN) must not come out, or the packet would not equal its re-encoding.
TEST(FramingCodec, IgnoredVelocityFieldsDecodeAsZero) {
  GnssFixRecord g;
  g.device_time_ns = 5;
  g.lat_deg = 43.7;
  g.lon_deg = 7.4;
  g.h_ellipsoid_m = 60;
  g.horizontal_accuracy_m = 3;
  g.vertical_accuracy_m = 5;
  g.has_velocity = false;
  g.velocity_enu_m_s = {std::numeric_limits<double>::quiet_NaN(), 1.0, -2.0};
  g.speed_accuracy_m_s = std::numeric_limits<double>::infinity();
  StreamDecoder d("test");
  d.push(encode_packet(g, 0), 1);
  const auto p = d.pop_packet();
  ASSERT_TRUE(p);
  const auto& back = std::get<GnssFixRecord>(p->packet);
  EXPECT_EQ(back.velocity_enu_m_s, (std::array<double, 3>{0, 0, 0}));
  EXPECT_EQ(back.speed_accuracy_m_s, 0.0);
  EXPECT_EQ(encode_packet(back, 0), encode_packet(p->packet, 0));
}

} // namespace
} // namespace ave::devices::framing
