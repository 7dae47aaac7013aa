// HID Sensors usage page mapping and decoding. No recorded input or feature reports of a sensor
// hub exist (the shared README says so), so every report here is BUILT from the real
// descriptors' field layout: values are written with write_field at the offsets the parser
// found, and the decoder must turn them back into the SI values computed here by hand.
#include "ave/base/core/error.hpp"
#include "devices/hid/hid_sensors.hpp"
#include "hid_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <stdexcept>

namespace {

using namespace ave::devices::hid;
using ave::test::hid::DescriptorBuilder;

constexpr double g0 = 9.80665;
constexpr double deg = std::numbers::pi / 180.0;

SensorHub load(const std::filesystem::path& p) {
  return SensorHub::from_descriptor(ave::test::hid::read_bytes(p), p.filename().string());
}

const SensorInput* find_input(const SensorHub& hub, SensorKind kind, std::optional<std::uint8_t> id = std::nullopt) {
  for (const auto& in : hub.inputs()) {
    if (in.kind == kind && (!id || in.report_id == *id)) return &in;
  }
  return nullptr;
}

// A zeroed input report of `id` with the ID byte in front.
std::vector<std::uint8_t> blank_report(const SensorHub& hub, ReportType type, std::uint8_t id) {
  const Report* r = hub.descriptor().find(type, id);
  EXPECT_NE(r, nullptr) << "report " << int(id);
  if (!r) return {};
  std::vector<std::uint8_t> out(hub.descriptor().wire_bytes(*r), 0);
  if (hub.descriptor().uses_report_ids) out[0] = id;
  return out;
}

std::span<std::uint8_t> payload_of(const SensorHub& hub, std::vector<std::uint8_t>& report) {
  std::span<std::uint8_t> s(report);
  return hub.descriptor().uses_report_ids ? s.subspan(1) : s;
}

void put(std::span<std::uint8_t> payload, const ScaledField& f, std::int64_t raw) {
  ASSERT_TRUE(insert_bits(payload, f.bit_offset, f.bit_size, static_cast<std::uint64_t>(raw)));
}

TEST(HidSensors, SurfacePro2DeclaresTheReadmeSensors) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_pro_2);
  const auto hub = load(path);
  EXPECT_TRUE(hub.warnings().empty()) << hub.warnings().front();
  ASSERT_NE(find_input(hub, SensorKind::accelerometer_3d, 1), nullptr);
  ASSERT_NE(find_input(hub, SensorKind::gyrometer_3d, 2), nullptr);
  // Its compass 3D collection reports only a compensated heading (0x0475), no flux vector, so
  // it yields no MagSample.
  EXPECT_EQ(find_input(hub, SensorKind::compass_3d), nullptr);
  bool compass_collection = false;
  for (const auto& c : hub.descriptor().collections) compass_collection |= c.usage == sensor_usage::compass_3d;
  EXPECT_TRUE(compass_collection);
  EXPECT_NE(find_input(hub, SensorKind::inclinometer_3d), nullptr);
  EXPECT_NE(find_input(hub, SensorKind::device_orientation), nullptr);
  for (const auto& in : hub.inputs()) {
    EXPECT_TRUE(in.collection.has_value());
    // Modifier usages (bits 12-15, e.g. 0x1452 change sensitivity) are never data fields.
    for (const auto& a : in.axis) {
      if (a) {
        EXPECT_EQ(sensor_usage_modifier(a->usage), 0u);
      }
    }
  }
}

TEST(HidSensors, SurfacePro2AccelDecodesToMetresPerSecondSquared) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_pro_2);
  const auto hub = load(path);
  const SensorInput* acc = find_input(hub, SensorKind::accelerometer_3d, 1);
  ASSERT_NE(acc, nullptr);
  EXPECT_EQ(acc->axis[0]->bit_offset, 56u);
  EXPECT_EQ(acc->axis[2]->bit_offset, 88u);
  EXPECT_FALSE(acc->timestamp_ns.has_value());
  auto report = blank_report(hub, ReportType::input, 1);
  ASSERT_EQ(report.size(), 15u);
  auto payload = payload_of(hub, report);
  put(payload, *acc->axis[0], 12);      // 0.012 g
  put(payload, *acc->axis[1], -250);    // -0.250 g
  put(payload, *acc->axis[2], -1003);   // -1.003 g (s16, exponent -3, default unit g)
  const auto readings = hub.decode(report, 777);
  ASSERT_EQ(readings.size(), 1u);
  const auto& a = std::get<ave::base::core::AccelSample>(readings[0]);
  EXPECT_NEAR(a.f_B_m_s2.x(), 0.012 * g0, 1e-12);
  EXPECT_NEAR(a.f_B_m_s2.y(), -0.250 * g0, 1e-12);
  EXPECT_NEAR(a.f_B_m_s2.z(), -1.003 * g0, 1e-12);
  EXPECT_EQ(a.t.host_ns, 777);
  EXPECT_EQ(a.t.device_ns, 0);
}

TEST(HidSensors, SurfacePro2GyroDecodesToRadiansPerSecond) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_pro_2);
  const auto hub = load(path);
  const SensorInput* gyr = find_input(hub, SensorKind::gyrometer_3d, 2);
  ASSERT_NE(gyr, nullptr);
  auto report = blank_report(hub, ReportType::input, 2);
  auto payload = payload_of(hub, report);
  put(payload, *gyr->axis[0], 900);     // 90.0 deg/s (exponent -1)
  put(payload, *gyr->axis[1], -15);     // -1.5 deg/s
  put(payload, *gyr->axis[2], 0);
  const auto readings = hub.decode(report, 1);
  ASSERT_EQ(readings.size(), 1u);
  const auto& w = std::get<ave::base::core::GyroSample>(readings[0]);
  EXPECT_NEAR(w.omega_B_rad_s.x(), 90.0 * deg, 1e-12);
  EXPECT_NEAR(w.omega_B_rad_s.y(), -1.5 * deg, 1e-12);
  EXPECT_EQ(w.omega_B_rad_s.z(), 0.0);
}

TEST(HidSensors, SurfacePro2Orientation) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_pro_2);
  const auto hub = load(path);
  const SensorInput* ori = find_input(hub, SensorKind::device_orientation);
  ASSERT_NE(ori, nullptr);
  for (const auto& q : ori->quaternion_xyzw) ASSERT_TRUE(q.has_value());
  auto oreport = blank_report(hub, ReportType::input, ori->report_id);
  auto opayload = payload_of(hub, oreport);
  // 90 degrees about z: (w, x, y, z) = (cos 45, 0, 0, sin 45); HID order x, y, z, w.
  const double c = std::sqrt(0.5);
  const double xyzw[4] = {0, 0, c, c};
  for (int i = 0; i < 4; ++i) put(opayload, *ori->quaternion_xyzw[i], std::llround(xyzw[i] / ori->quaternion_xyzw[i]->scale));
  const auto readings = hub.decode(oreport, 6);
  std::optional<OrientationSample> o;
  for (const auto& r : readings) {
    if (auto* p = std::get_if<OrientationSample>(&r)) o = *p;
  }
  ASSERT_TRUE(o.has_value());
  EXPECT_NEAR(o->w, c, 1e-3);
  EXPECT_NEAR(o->x, 0, 1e-9);
  EXPECT_NEAR(o->y, 0, 1e-9);
  EXPECT_NEAR(o->z, c, 1e-3);
  EXPECT_NEAR(o->w * o->w + o->x * o->x + o->y * o->y + o->z * o->z, 1.0, 1e-12);
}

TEST(HidSensors, LaptopStudioGyroIsS32ExponentMinus6) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_laptop_studio);
  const auto hub = load(path);
  const SensorInput* gyr = find_input(hub, SensorKind::gyrometer_3d, 180);
  ASSERT_NE(gyr, nullptr);
  EXPECT_EQ(gyr->axis[0]->bit_size, 32u);
  auto report = blank_report(hub, ReportType::input, 180);
  auto payload = payload_of(hub, report);
  put(payload, *gyr->axis[0], 123'456'789);   // 123.456789 deg/s
  put(payload, *gyr->axis[1], -2'000'000);    // -2 deg/s
  put(payload, *gyr->axis[2], 1);             // 1e-6 deg/s
  const auto readings = hub.decode(report, 9);
  ASSERT_EQ(readings.size(), 1u);
  const auto& w = std::get<ave::base::core::GyroSample>(readings[0]);
  EXPECT_NEAR(w.omega_B_rad_s.x(), 123.456789 * deg, 1e-12);
  EXPECT_NEAR(w.omega_B_rad_s.y(), -2.0 * deg, 1e-12);
  EXPECT_NEAR(w.omega_B_rad_s.z(), 1e-6 * deg, 1e-15);
  EXPECT_NE(find_input(hub, SensorKind::accelerometer_3d), nullptr);
  // The compass reports a heading (0x0476) only: no MagSample.
  EXPECT_EQ(find_input(hub, SensorKind::compass_3d), nullptr);
}

TEST(HidSensors, ChromebookPenSensorFieldsOutsideACollectionAreMapped) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::chromebook);
  const auto hub = load(path);
  const SensorInput* acc = find_input(hub, SensorKind::accelerometer_3d, 8);
  const SensorInput* gyr = find_input(hub, SensorKind::gyrometer_3d, 8);
  ASSERT_NE(acc, nullptr);
  ASSERT_NE(gyr, nullptr);
  EXPECT_FALSE(acc->collection.has_value());
  EXPECT_FALSE(gyr->collection.has_value());
  // The pen report inherits Unit Exponent (14) = -2 from the tilt fields; "Unit," clears the unit.
  EXPECT_NEAR(acc->axis[0]->scale, 0.01 * g0, 1e-15);
  auto report = blank_report(hub, ReportType::input, 8);
  auto payload = payload_of(hub, report);
  put(payload, *acc->axis[0], 100);     // 1.00 g
  put(payload, *acc->axis[1], -50);
  put(payload, *acc->axis[2], 2047);
  put(payload, *gyr->axis[0], -2047);
  put(payload, *gyr->axis[1], 1);
  put(payload, *gyr->axis[2], 0);
  const auto readings = hub.decode(report, 3);
  ASSERT_EQ(readings.size(), 2u);
  const auto& a = std::get<ave::base::core::AccelSample>(readings[0]);
  const auto& w = std::get<ave::base::core::GyroSample>(readings[1]);
  EXPECT_NEAR(a.f_B_m_s2.x(), 1.0 * g0, 1e-12);
  EXPECT_NEAR(a.f_B_m_s2.y(), -0.5 * g0, 1e-12);
  EXPECT_NEAR(a.f_B_m_s2.z(), 20.47 * g0, 1e-12);
  EXPECT_NEAR(w.omega_B_rad_s.x(), -20.47 * deg, 1e-12);
  EXPECT_NEAR(w.omega_B_rad_s.y(), 0.01 * deg, 1e-12);
  // Other report IDs carry no sensors.
  auto touch = blank_report(hub, ReportType::input, 1);
  EXPECT_TRUE(hub.decode(touch, 0).empty());
}

TEST(HidSensors, OutOfLogicalRangeMeansNoSampleAndShortReportsThrow) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_pro_2);
  const auto hub = load(path);
  const SensorInput* acc = find_input(hub, SensorKind::accelerometer_3d, 1);
  ASSERT_NE(acc, nullptr);
  auto report = blank_report(hub, ReportType::input, 1);
  put(payload_of(hub, report), *acc->axis[1], -32768);  // outside -32767..32767
  EXPECT_TRUE(hub.decode(report, 0).empty());
  report.resize(10);
  EXPECT_THROW(hub.decode(report, 0), ave::base::core::InputError);
  EXPECT_THROW(hub.decode(std::vector<std::uint8_t>{}, 0), ave::base::core::InputError);
}

// A descriptor of our own with explicit units and exponents, a timestamp, a modifier usage that
// must not be taken for data, a quaternion and a GPS location.
std::vector<std::uint8_t> generated_hub() {
  DescriptorBuilder b;
  b.usage_page(0x20).usage(0x01).collection(1);
  // Report 1: accelerometer in m/s² (Unit 0xE011), exponent -2, plus a 64-bit timestamp in
  // microseconds (seconds, exponent -6) and a change-sensitivity modifier field (0x1452) first.
  b.report_id(1).usage(0x73).collection(0);
  b.var_input(0x1453, 16, 0, 1000, 0, 0);                  // modifier of accel X: not data
  b.var_input(0x0453, 16, -32767, 32767, 0xE011, 0xE);
  b.var_input(0x0454, 16, -32767, 32767, 0xE011, 0xE);
  b.var_input(0x0455, 16, -32767, 32767, 0xE011, 0xE);
  b.usage(0x0529).logical_min(0).raw({0x27, 0xFF, 0xFF, 0xFF, 0xFF}).report_size(64).report_count(1).unit(0x1001).unit_exponent_nibble(0xA).input(2);
  // Feature report 1: interval (ms, u32), reporting state, power state, and a vendor byte.
  b.usage(0x030E).logical_min(0).raw({0x27, 0xFF, 0xFF, 0xFF, 0xFF}).report_size(32).report_count(1).unit(0).unit_exponent_nibble(0).feature(2);
  b.usage(0x0316).logical_min(1).logical_max(6).report_size(4).report_count(1).collection(2);
  b.usage(0x0840).usage(0x0841).usage(0x0842).usage(0x0843).usage(0x0844).usage(0x0845).feature(0).end_collection();
  b.usage(0x0319).logical_min(1).logical_max(6).report_size(4).report_count(1).collection(2);
  b.usage_min(0x0850).usage_max(0x0855).feature(0).end_collection();
  b.usage_page(0xFF00).usage(0x01).logical_min(0).logical_max(255).report_size(8).report_count(1).feature(2);
  b.usage_page(0x20);
  b.end_collection();
  // Report 2: gyro in rad/s (0xF012), exponent -4, u8 padding in between (constant).
  b.report_id(2).usage(0x76).collection(0);
  b.var_input(0x0457, 16, -32767, 32767, 0xF012, 0xC);
  b.report_size(8).report_count(1).input(0x01);
  b.var_input(0x0458, 16, -32767, 32767, 0xF012, 0xC);
  b.var_input(0x0459, 16, -32767, 32767, 0xF012, 0xC);
  b.end_collection();
  // Report 3: compass in gauss (0x00F0E101), exponent -3.
  b.report_id(3).usage(0x83).collection(0);
  b.usage(0x0485).usage(0x0486).usage(0x0487).logical_min(-32767).logical_max(32767).report_size(16).report_count(3);
  b.unit(0x00F0E101).unit_exponent_nibble(0xD).input(2);
  b.end_collection();
  // Report 4: GPS location: lat/lon s32 exponent -7 (degrees), altitude ellipsoid s32 cm, error
  // radius u16 exponent -1 (m).
  b.report_id(4).usage(0x53).collection(0);
  b.var_input(0x0413, 32, -2147483647, 2147483647, 0, 0x9);
  b.var_input(0x0414, 32, -2147483647, 2147483647, 0, 0x9);
  b.var_input(0x0405, 32, -2147483647, 2147483647, 0x11, 0);
  b.var_input(0x0409, 16, 0, 65535, 0, 0xF);
  b.end_collection();
  // Report 5: device orientation quaternion, s16 x 4, exponent -4.
  b.report_id(5).usage(0x8A).collection(0);
  b.var_input(0x0483, 16, -32767, 32767, 0, 0xC, 4);
  b.end_collection();
  // Report 6: an accelerometer in degrees: not an acceleration, so not decoded (a warning).
  b.report_id(6).usage(0x73).collection(0);
  b.var_input(0x0453, 16, -100, 100, 0x14, 0).var_input(0x0454, 16, -100, 100, 0x14, 0).var_input(0x0455, 16, -100, 100, 0x14, 0);
  b.end_collection();
  b.end_collection();
  return b.bytes();
}

TEST(HidSensorsGenerated, ExplicitUnitsAndExponents) {
  const auto hub = SensorHub::from_descriptor(generated_hub(), "generated");
  for (const auto& w : hub.warnings()) std::cerr << w << "\n";
  ASSERT_EQ(hub.warnings().size(), 1u);
  EXPECT_NE(hub.warnings()[0].find("not an acceleration"), std::string::npos) << hub.warnings()[0];
  EXPECT_EQ(find_input(hub, SensorKind::accelerometer_3d, 6), nullptr);

  const SensorInput* acc = find_input(hub, SensorKind::accelerometer_3d, 1);
  ASSERT_NE(acc, nullptr);
  EXPECT_EQ(acc->axis[0]->usage, 0x200453u);
  EXPECT_EQ(acc->axis[0]->bit_offset, 16u);  // after the 0x1453 modifier field
  ASSERT_TRUE(acc->timestamp_ns.has_value());
  auto r1 = blank_report(hub, ReportType::input, 1);
  auto p1 = payload_of(hub, r1);
  insert_bits(p1, 0, 16, 999);  // the modifier field: must not show up anywhere
  put(p1, *acc->axis[0], 981);  // 9.81 m/s²
  put(p1, *acc->axis[1], -1);
  put(p1, *acc->axis[2], 32767);
  put(p1, *acc->timestamp_ns, 1'234'567'890'123);  // µs
  auto readings = hub.decode(r1, 42);
  ASSERT_EQ(readings.size(), 1u);
  const auto& a = std::get<ave::base::core::AccelSample>(readings[0]);
  EXPECT_NEAR(a.f_B_m_s2.x(), 9.81, 1e-12);
  EXPECT_NEAR(a.f_B_m_s2.y(), -0.01, 1e-12);
  EXPECT_NEAR(a.f_B_m_s2.z(), 327.67, 1e-12);
  EXPECT_EQ(a.t.device_ns, 1'234'567'890'123'000);
  EXPECT_EQ(a.t.host_ns, 42);

  const SensorInput* gyr = find_input(hub, SensorKind::gyrometer_3d, 2);
  ASSERT_NE(gyr, nullptr);
  EXPECT_EQ(gyr->axis[1]->bit_offset, 24u);  // past the constant padding byte
  auto r2 = blank_report(hub, ReportType::input, 2);
  auto p2 = payload_of(hub, r2);
  put(p2, *gyr->axis[0], 31416);  // 3.1416 rad/s
  put(p2, *gyr->axis[1], -5);
  put(p2, *gyr->axis[2], 10000);
  readings = hub.decode(r2, 0);
  ASSERT_EQ(readings.size(), 1u);
  const auto& w = std::get<ave::base::core::GyroSample>(readings[0]);
  EXPECT_NEAR(w.omega_B_rad_s.x(), 3.1416, 1e-12);
  EXPECT_NEAR(w.omega_B_rad_s.y(), -0.0005, 1e-12);
  EXPECT_NEAR(w.omega_B_rad_s.z(), 1.0, 1e-12);

  const SensorInput* mag = find_input(hub, SensorKind::compass_3d, 3);
  ASSERT_NE(mag, nullptr);
  auto r3 = blank_report(hub, ReportType::input, 3);
  auto p3 = payload_of(hub, r3);
  put(p3, *mag->axis[0], 250);  // 0.250 gauss = 25 µT
  put(p3, *mag->axis[1], -400);
  put(p3, *mag->axis[2], 1);
  readings = hub.decode(r3, 0);
  ASSERT_EQ(readings.size(), 1u);
  const auto& m = std::get<ave::base::core::MagSample>(readings[0]);
  EXPECT_NEAR(m.m_B_uT.x(), 25.0, 1e-9);
  EXPECT_NEAR(m.m_B_uT.y(), -40.0, 1e-9);
  EXPECT_NEAR(m.m_B_uT.z(), 0.1, 1e-12);

  const SensorInput* gps = find_input(hub, SensorKind::location, 4);
  ASSERT_NE(gps, nullptr);
  auto r4 = blank_report(hub, ReportType::input, 4);
  auto p4 = payload_of(hub, r4);
  put(p4, *gps->latitude_deg, 475'566'123);
  put(p4, *gps->longitude_deg, -1'223'456'789);
  put(p4, *gps->altitude_ellipsoid_m, 12345);  // cm
  put(p4, *gps->error_radius_m, 35);           // 3.5 m
  readings = hub.decode(r4, 0);
  ASSERT_EQ(readings.size(), 1u);
  const auto& fix = std::get<ave::base::core::GnssFix>(readings[0]);
  EXPECT_NEAR(fix.lat_deg, 47.5566123, 1e-12);
  EXPECT_NEAR(fix.lon_deg, -122.3456789, 1e-12);
  EXPECT_NEAR(fix.h_ellipsoid_m, 123.45, 1e-9);
  EXPECT_NEAR(fix.horizontal_accuracy_m, 3.5, 1e-12);
  EXPECT_TRUE(std::isnan(fix.vertical_accuracy_m));

  const SensorInput* ori = find_input(hub, SensorKind::device_orientation, 5);
  ASSERT_NE(ori, nullptr);
  auto r5 = blank_report(hub, ReportType::input, 5);
  auto p5 = payload_of(hub, r5);
  // Unnormalised on purpose: (w, x, y, z) = (0.6, 0.8, 0, 0) * 0.5; HID order x, y, z, w.
  put(p5, *ori->quaternion_xyzw[0], 4000);
  put(p5, *ori->quaternion_xyzw[1], 0);
  put(p5, *ori->quaternion_xyzw[2], 0);
  put(p5, *ori->quaternion_xyzw[3], 3000);
  readings = hub.decode(r5, 0);
  ASSERT_EQ(readings.size(), 1u);
  const auto& o = std::get<OrientationSample>(readings[0]);
  EXPECT_NEAR(o.w, 0.6, 1e-12);
  EXPECT_NEAR(o.x, 0.8, 1e-12);
}

TEST(HidSensorsGenerated, PropertiesGetModifySet) {
  const auto hub = SensorHub::from_descriptor(generated_hub(), "generated");
  ASSERT_FALSE(hub.properties().empty());
  const SensorProperties& acc = hub.properties().front();
  EXPECT_EQ(acc.sensor_usage, 0x200073u);
  ASSERT_TRUE(acc.report_interval && acc.reporting_state && acc.power_state);
  EXPECT_EQ(acc.power_state->selectors.size(), 6u);
  // As read from the device: interval 100 ms, reporting state index 0 (value 1 = no events),
  // power D4 (value 6), vendor byte 0x5A.
  std::vector<std::uint8_t> current = {1, 100, 0, 0, 0, 0x61, 0x5A};
  auto got = hub.read_properties(acc, current);
  EXPECT_EQ(got.report_interval_ms, 100.0);
  EXPECT_EQ(got.reporting_state, reporting_state::no_events);
  EXPECT_EQ(got.power_state, power_state::d4_power_off);
  PropertySettings want;
  want.report_interval_ms = 10;
  want.reporting_state = reporting_state::all_events;
  want.power_state = power_state::d0_full_power;
  const auto out = hub.write_properties(acc, current, want);
  ASSERT_EQ(out.size(), current.size());
  EXPECT_EQ(out[0], 1);
  EXPECT_EQ(out[1], 10);
  EXPECT_EQ(out[5], 0x22);  // both nibbles: logical_min 1 + index 1
  EXPECT_EQ(out[6], 0x5A);  // untouched
  got = hub.read_properties(acc, out);
  EXPECT_EQ(got.report_interval_ms, 10.0);
  EXPECT_EQ(got.reporting_state, reporting_state::all_events);
  EXPECT_EQ(got.power_state, power_state::d0_full_power);
  PropertySettings bad;
  bad.power_state = 0x200999;
  EXPECT_THROW(hub.write_properties(acc, current, bad), std::invalid_argument);
  bad = {};
  bad.report_interval_ms = -1;
  EXPECT_THROW(hub.write_properties(acc, current, bad), std::invalid_argument);
  EXPECT_THROW(hub.write_properties(acc, std::vector<std::uint8_t>{1, 2, 3}, want), ave::base::core::InputError);
  EXPECT_THROW(hub.write_properties(acc, std::vector<std::uint8_t>{2, 100, 0, 0, 0, 0x61, 0x5A}, want), ave::base::core::InputError);
  EXPECT_THROW(hub.read_properties(acc, std::vector<std::uint8_t>{1, 2}), ave::base::core::InputError);
}

// Get-modify-set on the real Surface Pro 2 accelerometer feature report: every bit outside the
// three written fields stays as read.
TEST(HidSensors, SurfacePro2FeatureRoundTrip) {
  AVE_REQUIRE_SHARED_FILE(path, std::string(ave::test::hid::descriptor_dir) + ave::test::hid::surface_pro_2);
  const auto hub = load(path);
  const SensorProperties* acc = nullptr;
  for (const auto& p : hub.properties()) {
    if (p.sensor_usage == sensor_usage::accelerometer_3d) acc = &p;
  }
  ASSERT_NE(acc, nullptr);
  ASSERT_TRUE(acc->report_interval && acc->reporting_state && acc->power_state);
  EXPECT_EQ(acc->report_interval->report_id, 1);
  EXPECT_EQ(acc->report_interval->value.bit_offset, 8u);
  EXPECT_EQ(acc->report_interval->value.bit_size, 32u);
  EXPECT_EQ(acc->reporting_state->value.bit_offset, 56u);
  EXPECT_EQ(acc->power_state->value.bit_offset, 64u);
  ASSERT_EQ(acc->reporting_state->selectors.size(), 6u);
  EXPECT_EQ(acc->reporting_state->selectors[1], reporting_state::all_events);
  auto current = blank_report(hub, ReportType::feature, 1);
  for (std::size_t i = 1; i < current.size(); ++i) current[i] = static_cast<std::uint8_t>(0xA5 ^ (i * 37));
  current[8] = 0;  // reporting state: no events
  current[9] = 5;  // power state: D4
  PropertySettings want;
  want.report_interval_ms = 16;
  want.reporting_state = reporting_state::all_events;
  want.power_state = power_state::d0_full_power;
  const auto out = hub.write_properties(*acc, current, want);
  const auto got = hub.read_properties(*acc, out);
  EXPECT_EQ(got.report_interval_ms, 16.0);
  EXPECT_EQ(got.reporting_state, reporting_state::all_events);
  EXPECT_EQ(got.power_state, power_state::d0_full_power);
  EXPECT_EQ(out[0], 1);
  EXPECT_EQ(out[2], 16);
  EXPECT_EQ(out[8], 1);  // index of 0x0841 in 0x0840..0x0845, logical minimum 0
  EXPECT_EQ(out[9], 1);  // index of 0x0851
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (i >= 2 && i <= 5) continue;
    if (i == 8 || i == 9) continue;
    EXPECT_EQ(out[i], current[i]) << "byte " << i;
  }
  const auto before = hub.read_properties(*acc, current);
  EXPECT_EQ(before.reporting_state, reporting_state::no_events);
  EXPECT_EQ(before.power_state, power_state::d4_power_off);
}

TEST(HidSensors, EverySharedDescriptorMapsWithoutWarnings) {
  for (const char* name : {ave::test::hid::surface_pro_2, ave::test::hid::surface_3,
                           ave::test::hid::surface_laptop_studio, ave::test::hid::chromebook}) {
    const auto p = ave::test::hid::shared_descriptor(name);
    if (!p) GTEST_SKIP() << name << " is absent";
    const auto hub = load(*p);
    EXPECT_TRUE(hub.has_sensors()) << name;
    for (const auto& w : hub.warnings()) ADD_FAILURE() << name << ": " << w;
    // Decoding a zero report of every input ID never throws.
    for (const auto& r : hub.descriptor().reports) {
      if (r.type != ReportType::input) continue;
      auto report = blank_report(hub, ReportType::input, r.id);
      EXPECT_NO_THROW(hub.decode(report, 0)) << name << " report " << int(r.id);
    }
  }
}

} // namespace
