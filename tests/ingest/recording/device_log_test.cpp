// AVE's channels: DeviceMessage -> MCAP -> DeviceMessage must be bit-exact for every payload type,
// and the files must be what Foxglove expects (JSON with JSON Schemas, CompressedImage layout).
#include "recording_test_util.hpp"

#include "ingest/recording/device_log.hpp"
#include "test_support.hpp"

#include "ave/base/core/error.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <bit>
#include <cmath>
#include <limits>
#include <random>

namespace ave::ingest::recording {
namespace {

bool same_bits(double a, double b) {
  if (std::isnan(a) && std::isnan(b)) return true;  // NaN payloads are not kept (documented)
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
bool same_bits(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y()) && same_bits(a.z(), b.z());
}
bool same_time(const base::core::SampleTime& a, const base::core::SampleTime& b) { return a.device_ns == b.device_ns && a.host_ns == b.host_ns; }

bool same(const base::core::DeviceMessage& x, const base::core::DeviceMessage& y) {
  if (x.device != y.device || x.payload.index() != y.payload.index()) return false;
  return std::visit(
      [&](const auto& a) -> bool {
        using T = std::decay_t<decltype(a)>;
        const T& b = std::get<T>(y.payload);
        if constexpr (std::is_same_v<T, base::core::DeviceHello>) {
          return same_time(a.t, b.t) && a.kind == b.kind && a.make == b.make && a.model == b.model &&
                 a.serial == b.serial && a.platform == b.platform && a.config_json == b.config_json;
        } else if constexpr (std::is_same_v<T, base::core::GyroSample>) {
          return same_time(a.t, b.t) && same_bits(a.omega_B_rad_s, b.omega_B_rad_s);
        } else if constexpr (std::is_same_v<T, base::core::AccelSample>) {
          return same_time(a.t, b.t) && same_bits(a.f_B_m_s2, b.f_B_m_s2);
        } else if constexpr (std::is_same_v<T, base::core::MagSample>) {
          return same_time(a.t, b.t) && same_bits(a.m_B_uT, b.m_B_uT);
        } else if constexpr (std::is_same_v<T, base::core::GnssFix>) {
          return same_time(a.t, b.t) && same_bits(a.lat_deg, b.lat_deg) && same_bits(a.lon_deg, b.lon_deg) &&
                 same_bits(a.h_ellipsoid_m, b.h_ellipsoid_m) &&
                 same_bits(a.horizontal_accuracy_m, b.horizontal_accuracy_m) &&
                 same_bits(a.vertical_accuracy_m, b.vertical_accuracy_m) &&
                 a.velocity_enu_m_s.has_value() == b.velocity_enu_m_s.has_value() &&
                 (!a.velocity_enu_m_s || same_bits(*a.velocity_enu_m_s, *b.velocity_enu_m_s)) &&
                 same_bits(a.speed_accuracy_m_s, b.speed_accuracy_m_s);
        } else {
          return a.timing.frame_id == b.timing.frame_id && same_time(a.timing.exposure_start, b.timing.exposure_start) &&
                 a.timing.exposure_ns == b.timing.exposure_ns && a.encoding == b.encoding &&
                 a.width_px == b.width_px && a.height_px == b.height_px && same_bits(a.fx_px, b.fx_px) &&
                 same_bits(a.fy_px, b.fy_px) && same_bits(a.cx_px, b.cx_px) && same_bits(a.cy_px, b.cy_px) &&
                 a.data == b.data;
        }
      },
      x.payload);
}

// Doubles that stress the text round trip: random bit patterns, extremes, subnormals, -0.
class Doubles {
public:
  double next() {
    static constexpr double specials[] = {0.0,
                                          -0.0,
                                          1.0,
                                          -1.0,
                                          0.1,
                                          1e-300,
                                          std::numeric_limits<double>::min(),
                                          std::numeric_limits<double>::denorm_min(),
                                          -std::numeric_limits<double>::denorm_min(),
                                          std::numeric_limits<double>::max(),
                                          std::numeric_limits<double>::lowest(),
                                          std::numeric_limits<double>::epsilon(),
                                          9.80665,
                                          123456789.123456789,
                                          std::numeric_limits<double>::infinity(),
                                          -std::numeric_limits<double>::infinity(),
                                          std::numeric_limits<double>::quiet_NaN()};
    if (i_ < std::size(specials)) return specials[i_++];
    for (;;) {
      const double d = std::bit_cast<double>(rng_());
      if (std::isfinite(d)) return (rng_() % 2) ? d : std::ldexp(static_cast<double>(rng_() % 2000000) - 1e6, -20);
    }
  }
  Eigen::Vector3d vec() {
    const double a = next(), b = next(), c = next();
    return {a, b, c};
  }
  std::mt19937_64& rng() { return rng_; }

private:
  std::mt19937_64 rng_{7};
  std::size_t i_ = 0;
};

std::vector<base::core::DeviceMessage> sample_messages(int rounds) {
  Doubles d;
  std::vector<base::core::DeviceMessage> out;
  auto& rng = d.rng();
  for (int r = 0; r < rounds; ++r) {
    const std::string dev = r % 3 == 0 ? "pixel-7a" : (r % 3 == 1 ? "usb-0000:00:14.0-2/hid" : "rig 1 ü");
    const base::core::SampleTime t{static_cast<std::int64_t>(rng()) >> 1, static_cast<std::int64_t>(1'000'000'000LL + r * 1000)};
    if (r % 17 == 0) {
      base::core::DeviceHello h;
      h.t = t;
      h.kind = "phone";
      h.make = "Google";
      h.model = "Pixel \"7a\"\n";
      h.serial = std::to_string(r);
      h.config_json = R"({"R_B_C":[1,0,0,0,1,0,0,0,1]})";
      out.push_back({dev, h});
    }
    out.push_back({dev, base::core::GyroSample{t, d.vec()}});
    out.push_back({dev, base::core::AccelSample{t, d.vec()}});
    out.push_back({dev, base::core::MagSample{t, d.vec()}});
    if (r % 5 == 0) {
      base::core::GnssFix g;
      g.t = t;
      g.lat_deg = d.next();
      g.lon_deg = d.next();
      g.h_ellipsoid_m = d.next();
      g.horizontal_accuracy_m = d.next();
      g.vertical_accuracy_m = d.next();
      if (r % 10 == 0) g.velocity_enu_m_s = d.vec();
      g.speed_accuracy_m_s = d.next();
      out.push_back({dev, g});
    }
    if (r % 7 == 0) {
      base::core::CameraFrame c;
      c.timing.frame_id = r == 0 ? std::numeric_limits<std::uint64_t>::max() : static_cast<std::uint64_t>(r);
      c.timing.exposure_start = base::core::SampleTime{t.device_ns, t.host_ns};
      c.timing.exposure_ns = 8'333'333;
      c.encoding = r % 2 ? "jpeg" : "png";
      c.width_px = 640;
      c.height_px = 480;
      c.fx_px = d.next();
      c.fy_px = d.next();
      c.cx_px = 319.5;
      c.cy_px = 239.5;
      c.data.resize(static_cast<std::size_t>(r % 4 == 0 ? r % 3 : 1000 + r));  // 0, 1, 2 bytes hit the base64 padding
      for (auto& b : c.data) b = static_cast<std::uint8_t>(rng());
      out.push_back({dev, c});
    }
  }
  return out;
}

class DeviceLogRoundTrip : public ::testing::TestWithParam<Compression> {};

TEST_P(DeviceLogRoundTrip, EveryPayloadTypeIsBitExact) {
  ave::test::ScratchDir dir;
  const auto file = dir / "session.mcap";
  const auto msgs = sample_messages(120);
  DeviceLogOptions o;
  o.mcap.compression = GetParam();
  o.mcap.chunk_size_bytes = 16 * 1024;
  o.mcap.fsync_on_close = false;
  {
    DeviceLogWriter w;
    w.open(file, o);
    w.add_metadata("session", {{"label", "test"}});
    for (const auto& m : msgs) w.write(m);
    w.close();
  }
  DeviceLogReader r;
  r.open(file);
  std::size_t i = 0;
  while (auto e = r.next()) {
    ASSERT_LT(i, msgs.size());
    ASSERT_TRUE(same(e->message, msgs[i])) << "message " << i << " on " << e->topic;
    EXPECT_EQ(e->topic, device_topic(msgs[i].device, stream_of(msgs[i].payload)));
    const std::int64_t host = base::core::host_time_ns(msgs[i].payload);
    EXPECT_EQ(e->log_time_ns, static_cast<std::uint64_t>(std::max<std::int64_t>(host, 0)));
    EXPECT_EQ(e->publish_time_ns, e->log_time_ns);
    ++i;
  }
  EXPECT_EQ(i, msgs.size());
  EXPECT_EQ(r.skipped_messages(), 0U);
  // One channel per (device, stream), one schema per stream.
  EXPECT_EQ(r.summary().schemas.size(), 6U);
  EXPECT_EQ(r.summary().channels.size(), 18U);

  std::string skip;
  const auto v = test::validate_with_mcap_core(file, skip);
  if (!v) GTEST_SKIP() << skip;
  ASSERT_EQ(v->exit_code, 0) << v->raw;
  EXPECT_EQ(v->result["messageCount"].get<std::size_t>(), msgs.size());
  std::set<std::string> names;
  for (const auto& s : v->result["schemas"]) {
    EXPECT_EQ(s["encoding"], "jsonschema");
    names.insert(s["name"].get<std::string>());
  }
  EXPECT_TRUE(names.contains("foxglove.CompressedImage"));
  EXPECT_TRUE(names.contains("foxglove.LocationFix"));
  for (const auto& c : v->result["channels"]) EXPECT_EQ(c["messageEncoding"], "json");
}

INSTANTIATE_TEST_SUITE_P(Compressions, DeviceLogRoundTrip,
                         ::testing::Values(Compression::none, Compression::zstd, Compression::lz4),
                         test::compression_test_name);

TEST(DeviceLog, CameraMessageHasTheCompressedImageLayout) {
  base::core::CameraFrame c;
  c.timing.exposure_start = base::core::SampleTime{5, 3'000'000'123};
  c.timing.frame_id = 9;
  c.data = {0xFF, 0xD8, 0xFF};
  const auto j = nlohmann::json::parse(encode_payload_json({"cam0", c}));
  EXPECT_EQ(j["timestamp"]["sec"], 3);
  EXPECT_EQ(j["timestamp"]["nsec"], 123);
  EXPECT_EQ(j["frame_id"], "cam0");
  EXPECT_EQ(j["data"], "/9j/");
  EXPECT_EQ(j["format"], "jpeg");
  EXPECT_EQ(j["device_ns"], 5);
  EXPECT_EQ(j["host_ns"], 3'000'000'123LL);
  EXPECT_EQ(device_topic("cam0", DeviceStream::camera), "/cam0/camera");
  EXPECT_EQ(device_topic("a/b c", DeviceStream::gyro), "/a%2Fb%20c/gyro");
  const auto schema = nlohmann::json::parse(schema_json(DeviceStream::camera));
  for (const char* k : {"timestamp", "frame_id", "data", "format"}) EXPECT_TRUE(schema["properties"].contains(k)) << k;
}

TEST(DeviceLog, PublishTimeUsesTheClockMapping) {
  ave::test::ScratchDir dir;
  DeviceLogOptions o;
  o.mcap.fsync_on_close = false;
  o.device_to_host = [](const std::string&, std::int64_t device_ns) -> std::optional<std::int64_t> {
    return device_ns + 1000;
  };
  DeviceLogWriter w;
  w.open(dir / "p.mcap", o);
  w.write({"d", base::core::GyroSample{base::core::SampleTime{50, 7000}, Eigen::Vector3d(1, 2, 3)}});
  w.write({"d", base::core::GyroSample{base::core::SampleTime{60, -5}, Eigen::Vector3d(1, 2, 3)}});
  EXPECT_THROW(w.write({"", base::core::GyroSample{}}), std::invalid_argument);
  EXPECT_THROW(w.write({std::string(200, 'x'), base::core::GyroSample{}}), std::invalid_argument);
  w.close();
  DeviceLogReader r;
  r.open(dir / "p.mcap");
  auto a = r.next();
  ASSERT_TRUE(a);
  EXPECT_EQ(a->log_time_ns, 7000U);
  EXPECT_EQ(a->publish_time_ns, 1050U);
  auto b = r.next();
  ASSERT_TRUE(b);
  EXPECT_EQ(b->log_time_ns, 0U);  // negative host time clamps to 0
  EXPECT_EQ(std::get<base::core::GyroSample>(b->message.payload).t.host_ns, -5);  // the payload keeps it exactly
}

TEST(DeviceLog, BadPayloadsAreInputErrors) {
  const std::string in = "test-input";
  EXPECT_THROW(decode_payload_json(DeviceStream::gyro, "not json", in), base::core::InputError);
  EXPECT_THROW(decode_payload_json(DeviceStream::gyro, R"({"device_ns":1,"host_ns":2})", in), base::core::InputError);
  EXPECT_THROW(decode_payload_json(DeviceStream::gyro, R"({"device_ns":1.5,"host_ns":2,"omega_B_rad_s":{"x":1,"y":2,"z":3}})", in),
               base::core::InputError);
  EXPECT_THROW(decode_payload_json(DeviceStream::camera,
                                   R"({"device_ns":1,"host_ns":2,"sequence":1,"exposure_ns":0,"format":"jpeg","width_px":99999,"height_px":1,"fx_px":0,"fy_px":0,"cx_px":0,"cy_px":0,"data":""})",
                                   in),
               base::core::InputError);
  EXPECT_THROW(decode_payload_json(DeviceStream::camera,
                                   R"({"device_ns":1,"host_ns":2,"sequence":1,"exposure_ns":0,"format":"jpeg","width_px":1,"height_px":1,"fx_px":0,"fy_px":0,"cx_px":0,"cy_px":0,"data":"a=bc"})",
                                   in),
               base::core::InputError);
  try {
    decode_payload_json(DeviceStream::mag, "[]", in);
    ADD_FAILURE();
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), in);
  }
}

TEST(DeviceLog, ForeignChannelsAreSkippedAndCounted) {
  ave::test::ScratchDir dir;
  {
    McapWriterOptions o;
    o.fsync_on_close = false;
    McapWriter w(dir / "f.mcap", o);
    const auto c = w.add_channel(0, "/other", "json");
    const std::string d = "{}";
    w.write(c, 1, 1, std::span(reinterpret_cast<const std::uint8_t*>(d.data()), d.size()));
    w.close();
  }
  DeviceLogReader r;
  r.open(dir / "f.mcap");
  EXPECT_FALSE(r.next().has_value());
  EXPECT_EQ(r.skipped_messages(), 1U);
}

} // namespace
} // namespace ave::ingest::recording
