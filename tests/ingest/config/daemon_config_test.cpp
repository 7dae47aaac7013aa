// aved's configuration file: defaults, every key's error path, the shipped example, round trip.
#include "ingest/config/config.hpp"

#include "ave/base/core/error.hpp"
#include "test_support.hpp"

#include <nlohmann/json.hpp>

#include <fstream>
#include <string>

namespace {

using ave::ingest::config::DaemonConfig;
using nlohmann::json;
namespace fs = std::filesystem;

DaemonConfig parse(const json& j) { return ave::ingest::config::parse_daemon_config_text(j.dump(), "aved.json", "/etc/aved"); }
DaemonConfig parse_text(const std::string& s) { return ave::ingest::config::parse_daemon_config_text(s, "aved.json", "/etc/aved"); }

// The message parse() throws for `j`, or "" when it parses.
std::string error_of(const json& j) {
  try {
    (void)parse(j);
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), "aved.json");
    return e.what();
  }
  return "";
}
std::string error_of_text(const std::string& s) {
  try {
    (void)parse_text(s);
  } catch (const ave::base::core::InputError& e) {
    return e.what();
  }
  return "";
}

json phone(const std::string& id = "P1") { return {{"id", id}, {"kind", "phone"}, {"platform", "android"}}; }

TEST(DaemonConfig, EmptyObjectGivesDocumentedDefaults) {
  const DaemonConfig c = parse(json::object());
  EXPECT_EQ(c.user, "aved");
  EXPECT_EQ(c.log_level, ave::ingest::config::LogLevel::info);
  EXPECT_EQ(c.store.path, "/var/lib/aved/ave.sqlite");
  EXPECT_TRUE(c.recording.enabled);
  EXPECT_EQ(c.recording.dir, "/var/log/aved/recordings");
  EXPECT_EQ(c.recording.compression, ave::ingest::config::Compression::zstd);
  EXPECT_EQ(c.recording.chunk_bytes, 4u << 20);
  EXPECT_FALSE(c.recording.fsync_each_chunk);
  EXPECT_EQ(c.publish.socket, "/run/aved/aved.sock");
  EXPECT_EQ(c.publish.socket_mode, 0660u);
  EXPECT_FALSE(c.publish.tcp.enabled);
  EXPECT_EQ(c.publish.tcp.bind, "127.0.0.1");
  EXPECT_EQ(c.publish.tcp.port, 7460);
  EXPECT_EQ(c.sources.tcp.port, 7461);
  EXPECT_TRUE(std::holds_alternative<std::monostate>(c.world));
  EXPECT_FALSE(c.geoid_grid);
  EXPECT_FALSE(c.detector_model);
  EXPECT_EQ(c.queues.samples_capacity, 65536u);
  EXPECT_EQ(c.queues.frame_bytes_capacity, 256u << 20);
  EXPECT_EQ(c.queues.subscriber_capacity, 256u);
  EXPECT_TRUE(c.sources.aoa.enabled);
  EXPECT_EQ(c.sources.aoa.vendor_ids, ave::ingest::config::AoaSource::default_vendor_ids());
  EXPECT_EQ(c.sources.aoa.vendor_ids.front(), 0x18d1);
  EXPECT_TRUE(c.sources.hid_enabled);
  EXPECT_TRUE(c.devices.empty());
  EXPECT_EQ(c, DaemonConfig{});
}

TEST(DaemonConfig, DeviceDefaults) {
  const DaemonConfig c = parse({{"devices", {phone("P1"), {{"id", "cam"}, {"kind", "camera"}, {"fusion_group", "P1"}},
                                             {{"id", "r"}, {"kind", "rig"}}}}});
  ASSERT_EQ(c.devices.size(), 3u);
  EXPECT_EQ(c.devices[0].fusion_group, "P1");
  EXPECT_TRUE(c.devices[0].imu);
  EXPECT_FALSE(c.devices[1].imu);
  EXPECT_FALSE(c.devices[1].platform);
  EXPECT_EQ(c.devices[2].platform, ave::ingest::config::Platform::rig);
  EXPECT_EQ(c.devices[0].clock.to_string(), ave::fusion::clock::ClockModelOptions{}.to_string());
  EXPECT_EQ(c.find_device("cam"), &c.devices[1]);
  EXPECT_EQ(c.find_device("nope"), nullptr);
}

TEST(DaemonConfig, RelativePathsResolveAgainstTheFilesDirectory) {
  const DaemonConfig c = parse({{"store", {{"path", "db/ave.sqlite"}}},
                                {"recording", {{"dir", "../rec"}}},
                                {"world", {{"cache", "worlds/munich.aveworld"}}},
                                {"geoid", {{"grid", "/usr/share/egm96-5.pgm"}}},
                                {"models", {{"detector", "det.onnx"}}},
                                {"publish", {{"tcp", {{"token_file", "tok"}}}}}});
  EXPECT_EQ(c.store.path, "/etc/aved/db/ave.sqlite");
  EXPECT_EQ(c.recording.dir, "/etc/rec");
  const auto& w = std::get<ave::ingest::config::WorldCache>(c.world);
  EXPECT_EQ(w.cache, "/etc/aved/worlds/munich.aveworld");
  EXPECT_EQ(w.name, "munich");
  EXPECT_EQ(*c.geoid_grid, "/usr/share/egm96-5.pgm");
  EXPECT_EQ(*c.detector_model, "/etc/aved/det.onnx");
  EXPECT_EQ(*c.publish.tcp.token_file, "/etc/aved/tok");
}

TEST(DaemonConfig, ErrorsNameTheFileAndTheKeyPath) {
  json bad_r = phone("P2");
  bad_r["extrinsics"] = {{"R_B_C", {1, 0, 0, 0, 1, 0, 0, 0}}, {"t_B_C_m", {0, 0, 0}}};
  EXPECT_EQ(error_of({{"devices", {phone("P1"), bad_r}}}), "aved.json: devices[1].extrinsics.R_B_C: expected 9 numbers, got 8");
}

struct BadCase {
  json config;
  std::string expected;  // a substring of the message; the path is always part of it
};

TEST(DaemonConfig, EveryKeyRejectsBadValuesWithItsPath) {
  json d = phone();
  auto dev = [](json patch) {
    json p = phone();
    for (const auto& [k, v] : patch.items()) p[k] = v;
    return json{{"devices", {p}}};
  };
  const std::vector<BadCase> cases = {
      {{{"usr", "aved"}}, "aved.json: usr: unknown key (did you mean 'user'?)"},
      {{{"user", "root"}}, "aved.json: user: aved never runs as root"},
      {{{"user", "Bad User"}}, "aved.json: user: 'Bad User' is not a valid user name"},
      {{{"user", 5}}, "aved.json: user: expected a string, got a number"},
      {{{"log_level", "verbose"}}, "aved.json: log_level: 'verbose' is not one of trace|debug|info|warn|error|critical|off"},
      {{{"store", {{"path", ""}}}}, "aved.json: store.path: must not be empty"},
      {{{"store", {{"pth", "x"}}}}, "aved.json: store.pth: unknown key (did you mean 'path'?)"},
      {{{"store", "x"}}, "aved.json: store: expected an object, got a string"},
      {{{"recording", {{"enabled", "yes"}}}}, "aved.json: recording.enabled: expected true or false, got a string"},
      {{{"recording", {{"compression", "gzip"}}}}, "aved.json: recording.compression: 'gzip' is not one of none|zstd|lz4"},
      {{{"recording", {{"chunk_bytes", 1000}}}}, "aved.json: recording.chunk_bytes: 1000 is out of range [65536, 268435456] bytes"},
      {{{"recording", {{"chunk_bytes", 1.5e6}}}}, "aved.json: recording.chunk_bytes: expected an integer, got 1500000.0"},
      {{{"recording", {{"fsync_each_chunk", 1}}}}, "aved.json: recording.fsync_each_chunk: expected true or false"},
      {{{"recording", {{"dir", 3}}}}, "aved.json: recording.dir: expected a string"},
      {{{"publish", {{"socket_mode", "660x"}}}}, "aved.json: publish.socket_mode: '660x' is not an octal mode"},
      {{{"publish", {{"socket_mode", "0666"}}}}, "aved.json: publish.socket_mode: '0666' is world-writable"},
      {{{"publish", {{"socket_mode", "0460"}}}}, "aved.json: publish.socket_mode: '0460' must give the owner read and write"},
      {{{"publish", {{"socket_mode", 660}}}}, "aved.json: publish.socket_mode: expected a string"},
      {{{"publish", {{"socket", ""}}}}, "aved.json: publish.socket: must not be empty"},
      {{{"publish", {{"tcp", {{"enabled", true}, {"bind", "0.0.0.0"}}}}}},
       "aved.json: publish.tcp.bind: '0.0.0.0' is not a loopback address, so token_file is required"},
      {{{"publish", {{"tcp", {{"enabled", true}, {"bind", "::"}}}}}}, "aved.json: publish.tcp.bind: '::' is not a loopback"},
      {{{"publish", {{"tcp", {{"bind", "localhost"}}}}}}, "aved.json: publish.tcp.bind: 'localhost' is not an IPv4 or IPv6 address"},
      {{{"publish", {{"tcp", {{"port", 0}}}}}}, "aved.json: publish.tcp.port: 0 is out of range [1, 65535]"},
      {{{"publish", {{"tcp", {{"port", 70000}}}}}}, "aved.json: publish.tcp.port: 70000 is out of range [1, 65535]"},
      {{{"publish", {{"tcp", {{"token", "x"}}}}}}, "aved.json: publish.tcp.token: unknown key"},
      {{{"world", {{"cache", "w.json"}}}}, "aved.json: world.cache: '/etc/aved/w.json' is not an .aveworld file"},
      {{{"world", {{"name", "w"}}}}, "aved.json: world.cache: is required"},
      {{{"world", json::object()}}, "aved.json: world: give exactly one of {cache, name} or {anchor}"},
      {{{"world", {{"cache", "a.aveworld"}, {"anchor", {{"lat_deg", 0}, {"lon_deg", 0}}}}}}, "aved.json: world: give exactly one of {cache, name} or {anchor}"},
      {{{"world", {{"anchr", {}}}}}, "aved.json: world.anchr: unknown key (did you mean 'anchor'?)"},
      {{{"world", {{"anchor", {{"lat_deg", 91}, {"lon_deg", 0}}}}}}, "aved.json: world.anchor.lat_deg: 91 is out of range [-90, 90] deg"},
      {{{"world", {{"anchor", {{"lat_deg", 0}, {"lon_deg", -180.5}}}}}}, "aved.json: world.anchor.lon_deg: -180.5 is out of range [-180, 180] deg"},
      {{{"world", {{"anchor", {{"lat_deg", 0}, {"lon_deg", 0}, {"h_msl_m", "high"}}}}}}, "aved.json: world.anchor.h_msl_m: expected a number, got a string"},
      {{{"world", {{"anchor", {{"lon_deg", 0}}}}}}, "aved.json: world.anchor.lat_deg: is required"},
      {{{"geoid", {{"grid", false}}}}, "aved.json: geoid.grid: expected a string, got a boolean"},
      {{{"geoid", {{"file", "x"}}}}, "aved.json: geoid.file: unknown key"},
      {{{"models", {{"detector", ""}}}}, "aved.json: models.detector: must not be empty"},
      {{{"queues", {{"samples_capacity", 1}}}}, "aved.json: queues.samples_capacity: 1 is out of range [16, 16777216] messages"},
      {{{"queues", {{"samples_capacity", -5}}}}, "aved.json: queues.samples_capacity: -5 is out of range"},
      {{{"queues", {{"samples_capacity", 18446744073709551615u}}}}, "aved.json: queues.samples_capacity: 18446744073709551615 is out of range"},
      {{{"queues", {{"frame_bytes_capacity", 1024}}}}, "aved.json: queues.frame_bytes_capacity: 1024 is out of range"},
      {{{"queues", {{"subscriber_capacity", 0}}}}, "aved.json: queues.subscriber_capacity: 0 is out of range [1, 65536] messages"},
      {{{"sources", {{"tcp", {{"enabled", true}, {"bind", "192.168.1.2"}}}}}}, "aved.json: sources.tcp.bind: '192.168.1.2' is not a loopback"},
      {{{"sources", {{"aoa", {{"vendor_ids", {"18d1", "xyz"}}}}}}}, "aved.json: sources.aoa.vendor_ids[1]: expected a 4-digit hex USB vendor id"},
      {{{"sources", {{"aoa", {{"vendor_ids", {"18d1", "18D1"}}}}}}}, "aved.json: sources.aoa.vendor_ids[1]: vendor id 18d1 is listed twice"},
      {{{"sources", {{"aoa", {{"vendor_ids", "18d1"}}}}}}, "aved.json: sources.aoa.vendor_ids: expected an array, got a string"},
      {{{"sources", {{"hid", {{"enabled", 0}}}}}}, "aved.json: sources.hid.enabled: expected true or false"},
      {{{"sources", {{"v4l2", {{{"path", "/dev/video0"}}}}}}}, "aved.json: sources.v4l2[0].device_id: is required"},
      {{{"sources", {{"v4l2", {{{"device_id", "c"}}}}}}}, "aved.json: sources.v4l2[0].path: is required"},
      {{{"sources", {{"v4l2", {{{"device_id", "c"}, {"path", "video0"}}}}}}}, "aved.json: sources.v4l2[0].path: must be an absolute device path"},
      {{{"sources", {{"v4l2", {{{"device_id", "c"}, {"path", "/dev/video0"}, {"width_px", 0}}}}}}}, "aved.json: sources.v4l2[0].width_px: 0 is out of range [1, 16384] px"},
      {{{"sources", {{"v4l2", {{{"device_id", "c"}, {"path", "/dev/video0"}, {"height_px", 20000}}}}}}}, "aved.json: sources.v4l2[0].height_px: 20000 is out of range"},
      {{{"sources", {{"v4l2", {{{"device_id", "c"}, {"path", "/dev/video0"}, {"fps", 0}}}}}}}, "aved.json: sources.v4l2[0].fps: 0 is out of range"},
      {{{"sources", {{"v4l2", {{{"device_id", "c"}, {"path", "/dev/video0"}, {"format", "MJPEG"}}}}}}}, "aved.json: sources.v4l2[0].format: 'MJPEG' is not a fourcc"},
      {{{"sources", {{"v4l2", {{{"device_id", "c"}, {"path", "/dev/video0"}, {"fomat", "MJPG"}}}}}}}, "aved.json: sources.v4l2[0].fomat: unknown key (did you mean 'format'?)"},
      {{{"sources", {{"libcamera", {{{"device_id", "c"}}}}}}}, "aved.json: sources.libcamera[0].camera: is required"},
      {{{"sources", {{"libcamera", {{{"device_id", "c"}, {"camera", "x"}, {"width_px", -1}}}}}}}, "aved.json: sources.libcamera[0].width_px: -1 is out of range"},
      {{{"sources", {{"gpsd", {{{"device_id", "g"}, {"port", 0}}}}}}}, "aved.json: sources.gpsd[0].port: 0 is out of range"},
      {{{"sources", {{"gpsd", {{{"device_id", "g"}, {"host", "a b"}}}}}}}, "aved.json: sources.gpsd[0].host: 'a b' is not a host name"},
      {{{"sources", {{"gpsd", {{{"device_id", "g"}}, {{"device_id", "g"}}}}}}}, "aved.json: sources.gpsd[1].device_id: device_id 'g' is already used by sources.gpsd[0].device_id"},
      {{{"sources", {{"v4l2", {{{"device_id", "g"}, {"path", "/dev/video0"}}}}, {"gpsd", {{{"device_id", "g"}}}}}}},
       "aved.json: sources.gpsd[0].device_id: device_id 'g' is already used by sources.v4l2[0].device_id"},
      {{{"sources", {{"serial", {}}}}}, "aved.json: sources.serial: unknown key"},
      {{{"devices", {{{"kind", "phone"}}}}}, "aved.json: devices[0].id: is required"},
      {{{"devices", {{{"id", ""}, {"kind", "phone"}}}}}, "aved.json: devices[0].id: must not be empty"},
      {{{"devices", {{{"id", "x"}}}}}, "aved.json: devices[0].kind: is required (phone|rig|imu|camera|gnss)"},
      {{{"devices", {{{"id", "x"}, {"kind", "tablet"}}}}}, "aved.json: devices[0].kind: 'tablet' is not one of phone|rig|imu|camera|gnss"},
      {{{"devices", {{{"id", "x"}, {"kind", "phone"}}}}}, "aved.json: devices[0].platform: is required for a phone"},
      {{{"devices", {{{"id", "x"}, {"kind", "phone"}, {"platform", "rig"}}}}}, "aved.json: devices[0].platform: a phone's platform is android or ios"},
      {{{"devices", {{{"id", "x"}, {"kind", "phone"}, {"platform", "windows"}}}}}, "aved.json: devices[0].platform: 'windows' is not one of android|ios|rig"},
      {{{"devices", {phone("a"), phone("a")}}}, "aved.json: devices[1].id: 'a' is already the id of devices[0]"},
      {{{"devices", {phone("a"), {{"id", "b"}, {"kind", "imu"}, {"fusion_group", "a"}}}}},
       "aved.json: devices[1].imu: fusion group 'a' already takes its IMU from devices[0] ('a')"},
      {dev({{"imu", "true"}}), "aved.json: devices[0].imu: expected true or false"},
      {dev({{"fusion_group", ""}}), "aved.json: devices[0].fusion_group: must not be empty"},
      {dev({{"extrinsic", json::object()}}), "aved.json: devices[0].extrinsic: unknown key (did you mean 'extrinsics'?)"},
      {dev({{"extrinsics", json::object()}}), "aved.json: devices[0].extrinsics: give exactly one of {R_B_C, t_B_C_m}, {android} or {ios}"},
      {dev({{"extrinsics", {{"R_BC", json::array()}}}}), "aved.json: devices[0].extrinsics.R_BC: unknown key (did you mean 'R_B_C'?)"},
      {dev({{"extrinsics", {{"t_B_C_m", {0, 0, 0}}}}}), "aved.json: devices[0].extrinsics.R_B_C: is required"},
      {dev({{"extrinsics", {{"R_B_C", "I"}}}}), "aved.json: devices[0].extrinsics.R_B_C: expected 9 numbers, got a string"},
      {dev({{"extrinsics", {{"R_B_C", {1, 0, 0, 0, 1, 0, 0, 0, "1"}}}}}), "aved.json: devices[0].extrinsics.R_B_C[8]: expected a number, got a string"},
      {dev({{"extrinsics", {{"R_B_C", {1, 0, 0, 0, 1, 0, 0, 0, 1.001}}}}}), "aved.json: devices[0].extrinsics.R_B_C: not a rotation"},
      {dev({{"extrinsics", {{"R_B_C", {2, 0, 0, 0, 1, 0, 0, 0, 1}}}}}), "aved.json: devices[0].extrinsics.R_B_C: not a rotation"},
      {dev({{"extrinsics", {{"R_B_C", {1, 0, 0, 0, 1, 0, 0, 0, -1}}}}}), "aved.json: devices[0].extrinsics.R_B_C: a reflection, not a rotation (det = -1"},
      {dev({{"extrinsics", {{"R_B_C", {1, 0, 0, 0, 1, 0, 0, 0, 1}}, {"t_B_C_m", {0, 0}}}}}), "aved.json: devices[0].extrinsics.t_B_C_m: expected 3 numbers, got 2"},
      {dev({{"extrinsics", {{"R_B_C", {1, 0, 0, 0, 1, 0, 0, 0, 1}}, {"t_B_C_m", {0, 0, 500}}}}}), "aved.json: devices[0].extrinsics.t_B_C_m[2]: 500 is out of range [-100, 100] m"},
      {dev({{"extrinsics", {{"R_B_C", {1, 0, 0, 0, 1, 0, 0, 0, 1}}, {"android", json::object()}}}}), "aved.json: devices[0].extrinsics: give exactly one of"},
      {dev({{"extrinsics", {{"ios", json::object()}}}}), "aved.json: devices[0].extrinsics.ios: the device's platform is android"},
      {dev({{"extrinsics", {{"android", {{"facing", "up"}}}}}}), "aved.json: devices[0].extrinsics.android.facing: 'up' is not one of back|front"},
      {dev({{"extrinsics", {{"android", {{"screen_rotation", 45}}}}}}), "aved.json: devices[0].extrinsics.android.screen_rotation: 45 is not one of 0, 90, 180, 270"},
      {dev({{"extrinsics", {{"android", {{"screen_rotation", 360}}}}}}), "aved.json: devices[0].extrinsics.android.screen_rotation: 360 is out of range [0, 270] deg"},
      {dev({{"extrinsics", {{"android", {{"rotation", 90}}}}}}), "aved.json: devices[0].extrinsics.android.rotation: unknown key"},
      {dev({{"intrinsics", {{"width_px", 100}}}}), "aved.json: devices[0].intrinsics.height_px: is required"},
      {dev({{"intrinsics", {{"width_px", 0}, {"height_px", 10}, {"fx_px", 1}, {"fy_px", 1}, {"cx_px", 0}, {"cy_px", 0}}}}), "aved.json: devices[0].intrinsics.width_px: 0 is out of range [1, 65535] px"},
      {dev({{"intrinsics", {{"width_px", 10}, {"height_px", 10}, {"fx_px", -1}, {"fy_px", 1}, {"cx_px", 0}, {"cy_px", 0}}}}), "aved.json: devices[0].intrinsics.fx_px: -1 is out of range"},
      {dev({{"intrinsics", {{"width_px", 10}, {"height_px", 10}, {"fx_px", 1}, {"fy_px", 0}, {"cx_px", 0}, {"cy_px", 0}}}}), "aved.json: devices[0].intrinsics.fy_px: 0 is out of range"},
      {dev({{"intrinsics", {{"width_px", 10}, {"height_px", 10}, {"fx_px", 1}, {"fy_px", 1}, {"cx_px", 11}, {"cy_px", 0}}}}), "aved.json: devices[0].intrinsics.cx_px: 11 is out of range [0, 10] px"},
      {dev({{"intrinsics", {{"width_px", 10}, {"height_px", 10}, {"fx_px", 1}, {"fy_px", 1}, {"cx_px", 1}, {"cy_px", -1}}}}), "aved.json: devices[0].intrinsics.cy_px: -1 is out of range"},
      {dev({{"intrinsics", {{"width_px", 10}, {"height_px", 10}, {"fx_px", 1}, {"fy_px", 1}, {"cx_px", 1}, {"cy_px", 1}, {"k1", 11}}}}), "aved.json: devices[0].intrinsics.k1: 11 is out of range [-10, 10]"},
      {dev({{"intrinsics", {{"width_px", 10}, {"height_px", 10}, {"fx_px", 1}, {"fy_px", 1}, {"cx_px", 1}, {"cy_px", 1}, {"k2", "0"}}}}), "aved.json: devices[0].intrinsics.k2: expected a number"},
      {dev({{"intrinsics", {{"width_px", 10}, {"height_px", 10}, {"fx_px", 1}, {"fy_px", 1}, {"cx_px", 1}, {"cy_px", 1}, {"k3", 0}}}}), "aved.json: devices[0].intrinsics.k3: unknown key"},
      {dev({{"clock", {{"window_s", 5}}}}), "aved.json: devices[0].clock.window_s: unknown key (did you mean 'window_ns'?)"},
      {dev({{"clock", {{"window_ns", "60s"}}}}), "aved.json: devices[0].clock.window_ns: expected an integer, got a string"},
      {dev({{"clock", {{"window_ns", 1.5}}}}), "aved.json: devices[0].clock.window_ns: expected an integer, got 1.5"},
      {dev({{"clock", {{"jump_confirm_points", 0}}}}), "aved.json: devices[0].clock.jump_confirm_points: 0 is out of range [1, 1000000]"},
      {dev({{"clock", {{"window_ns", 0}}}}), "aved.json: devices[0].clock.window_ns: 0 is out of range ≥ 1 ns"},
      {dev({{"clock", {{"max_drift_ppm", -1}}}}), "aved.json: devices[0].clock.max_drift_ppm: -1 is out of range [0, 100000] ppm"},
      // Each value alone is valid; together they are not.
      {dev({{"clock", {{"window_ns", 5'000'000'000}, {"bucket_ns", 6'000'000'000}}}}),
       "aved.json: devices[0].clock: clock model options: bucket_ns must be in (0, window_ns)"},
      {{{"devices", json::array({json::array({"id", "x"})})}}, "aved.json: devices[0]: expected an object, got an array"},
      {{{"devices", phone()}}, "aved.json: devices: expected an array, got an object"},
  };
  for (const BadCase& c : cases) {
    const std::string e = error_of(c.config);
    EXPECT_NE(e.find(c.expected), std::string::npos) << "config " << c.config.dump() << "\n  gave '" << e
                                                     << "'\n  want '" << c.expected << "'";
  }
}

TEST(DaemonConfig, MalformedTextAndDuplicateKeys) {
  EXPECT_NE(error_of_text("{\n  \"user\": \"aved\",\n}").find("aved.json: not valid JSON: parse error at line 3"), std::string::npos)
      << error_of_text("{\n  \"user\": \"aved\",\n}");
  EXPECT_NE(error_of_text("").find("aved.json: not valid JSON"), std::string::npos);
  EXPECT_EQ(error_of_text("[]"), "aved.json: expected an object, got an array");
  EXPECT_EQ(error_of_text(R"({"user": "a", "user": "b"})"), "aved.json: user: duplicate key");
  EXPECT_EQ(error_of_text(R"({"devices": [{"id": "a", "kind": "phone", "platform": "ios"},
                                          {"id": "b", "kind": "imu", "id": "c"}]})"),
            "aved.json: devices[1].id: duplicate key");
  EXPECT_EQ(error_of_text(R"({"sources": {"aoa": {"enabled": true}, "aoa": {}}})"), "aved.json: sources.aoa: duplicate key");
  // Oversized input is refused before it is parsed.
  const std::string big(DaemonConfig::kMaxFileBytes + 1, ' ');
  EXPECT_NE(error_of_text(big).find("a configuration file is at most"), std::string::npos);
}

TEST(DaemonConfig, ListsAreBounded) {
  json many = json::array();
  for (std::size_t i = 0; i <= DaemonConfig::kMaxListEntries; ++i) many.push_back(phone("p" + std::to_string(i)));
  EXPECT_NE(error_of({{"devices", many}}).find("aved.json: devices: 257 entries; at most 256"), std::string::npos);
}

TEST(DaemonConfig, NonLoopbackBindWithTokenIsAccepted) {
  const DaemonConfig c = parse({{"sources", {{"tcp", {{"enabled", true}, {"bind", "::"}, {"port", 9000}, {"token_file", "/etc/aved/t"}}}}},
                                {"publish", {{"tcp", {{"enabled", true}, {"bind", "::1"}}}}}});
  EXPECT_TRUE(c.sources.tcp.enabled);
  EXPECT_EQ(c.sources.tcp.port, 9000);
  EXPECT_EQ(c.publish.tcp.bind, "::1");
  EXPECT_FALSE(c.publish.tcp.token_file);
  // Loopback in its other spellings needs no token either.
  EXPECT_NO_THROW(parse({{"publish", {{"tcp", {{"enabled", true}, {"bind", "127.1.2.3"}}}}}}));
  EXPECT_NO_THROW(parse({{"publish", {{"tcp", {{"enabled", true}, {"bind", "::ffff:127.0.0.1"}}}}}}));
  // A disabled endpoint is not checked for a token.
  EXPECT_NO_THROW(parse({{"publish", {{"tcp", {{"enabled", false}, {"bind", "0.0.0.0"}}}}}}));
}

TEST(DaemonConfig, PhoneMountsGiveProperRotations) {
  using ave::ingest::config::Facing;
  using ave::ingest::config::phone_R_B_C;
  // Back camera, portrait: image x along body x, image y down (-y_B), looking out the back (-z_B).
  EXPECT_EQ(phone_R_B_C(Facing::back, 0), (std::array<double, 9>{1, 0, 0, 0, -1, 0, 0, 0, -1}));
  EXPECT_EQ(phone_R_B_C(Facing::front, 0), (std::array<double, 9>{-1, 0, 0, 0, -1, 0, 0, 0, 1}));
  // Device turned counter-clockwise (UI rotation 90): image right = -y_B, image down = -x_B.
  const auto r90 = phone_R_B_C(Facing::back, 90);
  EXPECT_EQ(r90, (std::array<double, 9>{0, -1, 0, -1, 0, 0, 0, 0, -1}));
  for (Facing f : {Facing::back, Facing::front})
    for (int r : {0, 90, 180, 270}) {
      json dv = phone();
      dv["extrinsics"] = {{"R_B_C", phone_R_B_C(f, r)}};
      EXPECT_NO_THROW(parse({{"devices", {dv}}})) << "facing " << static_cast<int>(f) << " rotation " << r;
    }
  EXPECT_THROW(phone_R_B_C(Facing::back, 45), std::invalid_argument);

  json dv = phone();
  dv["extrinsics"] = {{"android", {{"facing", "front"}, {"screen_rotation", 270}}}};
  const DaemonConfig c = parse({{"devices", {dv}}});
  ASSERT_TRUE(c.devices[0].extrinsics && c.devices[0].extrinsics->mount);
  EXPECT_EQ(c.devices[0].extrinsics->R_B_C, phone_R_B_C(Facing::front, 270));
  EXPECT_EQ(c.devices[0].extrinsics->mount->screen_rotation_deg, 270);
}

TEST(DaemonConfig, ClockOptionsReachTheFusionModule) {
  json dv = phone();
  dv["clock"] = {{"window_ns", 30'000'000'000}, {"max_drift_ppm", 250.5}, {"jump_confirm_points", 5}};
  const DaemonConfig c = parse({{"devices", {dv}}});
  EXPECT_EQ(c.devices[0].clock.window_ns, 30'000'000'000);
  EXPECT_DOUBLE_EQ(c.devices[0].clock.max_drift_ppm, 250.5);
  EXPECT_EQ(c.devices[0].clock.jump_confirm_points, 5);
  EXPECT_EQ(c.devices[0].clock.bucket_ns, ave::fusion::clock::ClockModelOptions{}.bucket_ns);
}

TEST(DaemonConfig, ShippedExampleParses) {
  const fs::path example = ave::test::source_dir() / "systemd" / "aved.example.json";
  const DaemonConfig c = ave::ingest::config::load_daemon_config(example);
  EXPECT_EQ(c.source, example);
  EXPECT_EQ(c.user, "aved");
  ASSERT_EQ(c.devices.size(), 4u);
  EXPECT_TRUE(std::holds_alternative<ave::ingest::config::WorldAnchor>(c.world));
  ASSERT_EQ(c.sources.v4l2.size(), 1u);
  ASSERT_TRUE(c.sources.tcp.token_file);
  // The rig's group takes its IMU from the imu device only.
  int imus = 0;
  for (const auto& d : c.devices) imus += (d.fusion_group == "rig0" && d.imu) ? 1 : 0;
  EXPECT_EQ(imus, 1);
  EXPECT_EQ(c, ave::ingest::config::parse_daemon_config_text(c.to_json(), "printed", "/"));
}

TEST(DaemonConfig, RoundTripThroughToJson) {
  json cam = {{"id", "cam"}, {"kind", "camera"}, {"fusion_group", "P1"},
              {"extrinsics", {{"R_B_C", {0, -1, 0, 1, 0, 0, 0, 0, 1}}, {"t_B_C_m", {0.1, -0.25, 1.0 / 3.0}}}},
              {"intrinsics", {{"width_px", 640}, {"height_px", 480}, {"fx_px", 500.123456789}, {"fy_px", 501},
                              {"cx_px", 320.5}, {"cy_px", 240.25}, {"k1", -0.1}, {"k2", 0.01}}}};
  json ios = {{"id", "iphone"}, {"kind", "phone"}, {"platform", "ios"}, {"imu", false},
              {"extrinsics", {{"ios", {{"facing", "front"}, {"screen_rotation", 180}}}}},
              {"clock", {{"max_drift_ppm", 123.456}}}};
  const DaemonConfig a = parse({{"user", "ave_svc"},
                                {"log_level", "debug"},
                                {"recording", {{"compression", "lz4"}, {"chunk_bytes", 65536}, {"fsync_each_chunk", true}}},
                                {"publish", {{"socket_mode", "640"}, {"tcp", {{"enabled", true}, {"bind", "10.0.0.1"}, {"token_file", "t"}}}}},
                                {"world", {{"cache", "/srv/w.aveworld"}, {"name", "Munich old town"}}},
                                {"models", {{"detector", "m.onnx"}}},
                                {"sources", {{"aoa", {{"enabled", false}, {"vendor_ids", {"04E8"}}}},
                                             {"libcamera", {{{"device_id", "lc"}, {"camera", "/base/soc/i2c0mux/i2c@1/imx708@1a"}}}},
                                             {"gpsd", {{{"device_id", "g"}, {"host", "gps.local"}}}}}},
                                {"devices", {phone("P1"), cam, ios}}});
  EXPECT_EQ(a.publish.socket_mode, 0640u);
  EXPECT_EQ(a.sources.aoa.vendor_ids, std::vector<std::uint16_t>{0x04e8});
  const std::string text = a.to_json();
  const DaemonConfig b = ave::ingest::config::parse_daemon_config_text(text, "printed", "/elsewhere");
  EXPECT_EQ(a, b);
  EXPECT_EQ(text, b.to_json());
  // Every key is printed: the defaults the file left out are visible.
  const json j = json::parse(text);
  EXPECT_EQ(j["queues"]["samples_capacity"], 65536);
  EXPECT_EQ(j["devices"][0]["clock"]["window_ns"], 60'000'000'000);
  EXPECT_EQ(j["devices"][0]["fusion_group"], "P1");
  EXPECT_EQ(j["publish"]["socket_mode"], "0640");
  // A change is seen by operator==.
  DaemonConfig c = b;
  c.devices[2].clock.max_drift_ppm = 1.0;
  EXPECT_FALSE(c == a);
}

TEST(DaemonConfig, LoadReportsUnreadableFiles) {
  ave::test::ScratchDir dir;
  try {
    (void)ave::ingest::config::load_daemon_config(dir / "missing.json");
    FAIL() << "no error";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(e.input(), (dir / "missing.json").string());
    EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos);
  }
  EXPECT_THROW((void)ave::ingest::config::load_daemon_config(dir.path()), ave::base::core::InputError);
  {
    std::ofstream(dir / "aved.json") << R"({"store": {"path": "ave.sqlite"}, "devices": [{"id": "x", "kind": "gnss", "extrinsics": 1}]})";
  }
  try {
    (void)ave::ingest::config::load_daemon_config(dir / "aved.json");
    FAIL() << "no error";
  } catch (const ave::base::core::InputError& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "aved.json").string() + ": devices[0].extrinsics: expected an object, got a number");
  }
  {
    std::ofstream(dir / "ok.json") << R"({"store": {"path": "ave.sqlite"}})";
  }
  EXPECT_EQ(ave::ingest::config::load_daemon_config(dir / "ok.json").store.path, dir / "ave.sqlite");
}

} // namespace
