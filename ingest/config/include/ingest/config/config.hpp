#pragma once
// The configuration of the daemon `aved`: one JSON file (docs/CONFIG.md lists every key, its
// type, unit, default and valid range), parsed and validated into the value type DaemonConfig.
//
// Every problem is an ave::base::core::InputError whose message names the file and the key path, e.g.
//   aved.json: devices[1].extrinsics.R_B_C: expected 9 numbers, got 8
// Unknown keys are errors (a typo must not silently become a default); so are duplicated keys.
// Relative paths in the file resolve against the directory of the file; defaults are absolute
// (the directories the systemd unit creates: /var/lib/aved, /var/log/aved, /run/aved).
// Parsing only reads the one file: whether paths exist is checked by the parts that open them.
#include "ave/base/options/options.hpp"
#include "fusion/clock/clock_model.hpp"
#include "fusion/tracking/world_tracker.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace ave::ingest::config {

enum class LogLevel { trace, debug, info, warn, error, critical, off };
enum class Compression { none, zstd, lz4 };
enum class DeviceKind { phone, rig, imu, camera, gnss };
enum class Platform { android, ios, rig };
enum class Facing { back, front };

// The JSON spelling of each enum value ("warn", "zstd", "phone", ...).
std::string_view to_string(LogLevel v);
std::string_view to_string(Compression v);
std::string_view to_string(DeviceKind v);
std::string_view to_string(Platform v);
std::string_view to_string(Facing v);

// A TCP listening endpoint. `bind` is an IPv4 or IPv6 address literal; a bind address that is
// not loopback (127.0.0.0/8, ::1) requires `token_file` (clients authenticate with its content).
struct TcpEndpoint {
  bool enabled = false;
  std::string bind = "127.0.0.1";
  std::uint16_t port = 0;                           // 1..65535 (defaults differ per endpoint)
  std::optional<std::filesystem::path> token_file;  // absolute after parsing
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const TcpEndpoint&) const = default;
};

struct StoreConfig {
  std::filesystem::path path = "/var/lib/aved/ave.sqlite";
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const StoreConfig&) const = default;
};

struct RecordingConfig {
  static constexpr std::uint64_t kMinChunkBytes = 64 * 1024;
  static constexpr std::uint64_t kMaxChunkBytes = 256ull * 1024 * 1024;
  bool enabled = true;
  std::filesystem::path dir = "/var/log/aved/recordings";
  Compression compression = Compression::zstd;
  std::uint64_t chunk_bytes = 4ull * 1024 * 1024;  // [kMinChunkBytes, kMaxChunkBytes]
  bool fsync_each_chunk = false;                   // durability vs. SD-card wear/latency
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const RecordingConfig&) const = default;
};

struct PublishConfig {
  std::filesystem::path socket = "/run/aved/aved.sock";
  std::uint32_t socket_mode = 0660;  // permission bits, <= 0777, never world-writable
  TcpEndpoint tcp{false, "127.0.0.1", 7460, std::nullopt};
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const PublishConfig&) const = default;
};

// A world loaded from a cache file built by `ave world build`.
struct WorldCache {
  std::filesystem::path cache;  // an .aveworld file
  std::string name;             // the world's name; default (when the file gives none): the file name without extension
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const WorldCache&) const = default;
};
// A world frame W (ENU) anchored at a geodetic point, without a prebuilt world.
struct WorldAnchor {
  double lat_deg = 0.0;  // [-90, 90]
  double lon_deg = 0.0;  // [-180, 180]
  double h_msl_m = 0.0;  // orthometric (EGM96) height, [-500, 9000] m
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const WorldAnchor&) const = default;
};
// Absent "world": std::monostate, no world from configuration (the pipeline decides the anchor).
using WorldConfig = std::variant<std::monostate, WorldCache, WorldAnchor>;

struct QueuesConfig {
  static constexpr std::uint64_t kMaxSamples = 1ull << 24;
  static constexpr std::uint64_t kMinFrameBytes = 1ull << 20;
  static constexpr std::uint64_t kMaxFrameBytes = 16ull << 30;
  static constexpr std::uint64_t kMaxSubscriber = 1ull << 16;
  std::uint64_t samples_capacity = 65536;             // messages, [16, kMaxSamples]
  std::uint64_t frame_bytes_capacity = 256ull << 20;  // bytes, [kMinFrameBytes, kMaxFrameBytes]
  std::uint64_t subscriber_capacity = 256;            // messages per subscriber, [1, kMaxSubscriber]
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const QueuesConfig&) const = default;
};

// The detection stage (ingest/detection_stage): detectors on worker threads beside ingest, detections
// placed in the world and tracked, all stored. It never stalls ingest: a full queue skips frames.
struct DetectionConfig {
  static constexpr std::int64_t kMaxWorkers = 64;
  static constexpr std::int64_t kMaxQueue = 4096;
  bool enabled = false;                        // default: true when models.detector is given
  std::optional<std::filesystem::path> model;  // absent: models.detector; neither: HOG people detector
  std::uint32_t workers = 1;                   // detector threads, [1, kMaxWorkers]
  std::uint32_t queue_capacity = 4;            // frames waiting for a worker, [1, kMaxQueue]
  std::vector<std::string> classes;            // labels to keep; empty: every class of the model
  double confidence = 0.25;                    // detector confidence threshold, [0, 1]
  fusion::tracking::TrackerOptions tracker;            // the keys of TrackerOptions::to_json; missing keys keep defaults
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const DetectionConfig& o) const;
};

struct V4l2Source {
  std::string device_id;          // the id its messages carry; unique among all sources
  std::filesystem::path path;     // absolute device node, e.g. /dev/video0 or /dev/v4l/by-id/...
  std::uint32_t width_px = 1920;  // [1, 16384]
  std::uint32_t height_px = 1080; // [1, 16384]
  double fps = 30.0;              // (0, 1000]
  std::string format = "MJPG";    // a V4L2 fourcc, 4 printable ASCII characters
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const V4l2Source&) const = default;
};

struct LibcameraSource {
  std::string device_id;
  std::string camera;             // libcamera camera id (as `cam --list` prints it)
  std::uint32_t width_px = 1920;  // [1, 16384]
  std::uint32_t height_px = 1080; // [1, 16384]
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const LibcameraSource&) const = default;
};

struct GpsdSource {
  std::string device_id;
  std::string host = "127.0.0.1";  // host name or address of gpsd
  std::uint16_t port = 2947;       // 1..65535
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const GpsdSource&) const = default;
};

struct AoaSource {
  bool enabled = true;
  // USB vendor ids of phones the daemon switches into accessory mode. Keep in step with
  // systemd/70-aved.rules, which gives the daemon access to these vendors' devices.
  std::vector<std::uint16_t> vendor_ids = default_vendor_ids();
  static std::vector<std::uint16_t> default_vendor_ids();
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const AoaSource&) const = default;
};

struct SourcesConfig {
  TcpEndpoint tcp{false, "127.0.0.1", 7461, std::nullopt};
  AoaSource aoa;
  bool hid_enabled = true;
  std::vector<V4l2Source> v4l2;          // at most kMaxListEntries
  std::vector<LibcameraSource> libcamera;
  std::vector<GpsdSource> gpsd;
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const SourcesConfig&) const = default;
};

// How a phone's camera sits in its body frame, declared instead of a matrix.
struct PhoneMount {
  Platform platform = Platform::android;  // android or ios
  Facing facing = Facing::back;
  int screen_rotation_deg = 0;            // 0, 90, 180, 270 (UI rotation, see CONFIG.md)
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const PhoneMount&) const = default;
};

// Camera -> body: p_B = R_B_C * p_C + t_B_C_m. R_B_C is row-major and a proper rotation.
struct Extrinsics {
  std::array<double, 9> R_B_C{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 3> t_B_C_m{0, 0, 0};
  // Set when the file declared a PhoneMount; R_B_C was then computed from it (phone_R_B_C).
  std::optional<PhoneMount> mount;
  bool operator==(const Extrinsics&) const = default;
  // The file's three forms of std::optional<Extrinsics> (a matrix, {"android": mount},
  // {"ios": mount}), as options forms (ave/base/options).
  static std::vector<base::options::Form<std::optional<Extrinsics>>> forms();
};

// Pinhole + 2-term radial distortion for the image as stored (EXIF orientation applied).
struct Intrinsics {
  std::uint32_t width_px = 0;   // [1, 65535]
  std::uint32_t height_px = 0;  // [1, 65535]
  double fx_px = 0.0;           // > 0
  double fy_px = 0.0;           // > 0
  double cx_px = 0.0;           // [0, width_px]
  double cy_px = 0.0;           // [0, height_px]
  double k1 = 0.0;              // [-10, 10]
  double k2 = 0.0;              // [-10, 10]
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  bool operator==(const Intrinsics&) const = default;
};

struct DeviceConfig {
  std::string id;                     // serial or bus path; unique; 1..256 printable characters
  DeviceKind kind = DeviceKind::phone;
  std::optional<Platform> platform;   // required for phones; rigs default to Platform::rig
  std::string fusion_group;           // default (none in the file): id. Devices in one group feed one estimator.
  bool imu = false;                   // default (none in the file): true for phone, rig, imu; at most one per group
  std::optional<Extrinsics> extrinsics;
  std::optional<Intrinsics> intrinsics;
  fusion::clock::ClockModelOptions clock;    // the fusion defaults for keys the file leaves out
  // Its keys, units and ranges (ave/base/options): the JSON reader and writer and docs/CONFIG.md.
  void visit(base::options::Fields& f);
  friend bool operator==(const DeviceConfig& a, const DeviceConfig& b);
};

struct DaemonConfig {
  static constexpr std::size_t kMaxFileBytes = 1u << 20;
  static constexpr std::size_t kMaxListEntries = 256;  // per list: devices, v4l2, gpsd, ...

  std::filesystem::path source;  // the file it was read from ("" for a default-constructed one)
  std::string user = "aved";     // service account; never "root"
  LogLevel log_level = LogLevel::info;
  StoreConfig store;
  RecordingConfig recording;
  PublishConfig publish;
  WorldConfig world;
  std::optional<std::filesystem::path> geoid_grid;      // EGM96 undulation grid (NOAA GTX, as PROJ ships it)
  std::optional<std::filesystem::path> detector_model;  // object detector model file (models.detector)
  DetectionConfig detection;
  QueuesConfig queues;
  SourcesConfig sources;
  std::vector<DeviceConfig> devices;

  // Every key of the file (ave/base/options), as JSON paths: "store.path",
  // "detection.tracker.max_coast_s", "devices[i].clock.window_ns", ...: the reader, to_json and
  // docs/CONFIG.md's tables are made from it. The rules across keys are parse_daemon_config_text's.
  void visit(base::options::Fields& f);

  // The device with this id, or nullptr.
  const DeviceConfig* find_device(std::string_view id) const;
  // The detector model the detection stage loads: detection.model, else models.detector.
  std::optional<std::filesystem::path> detection_model() const { return detection.model ? detection.model : detector_model; }

  // The effective configuration as JSON text (every key, defaults filled, absolute paths);
  // parse_daemon_config_text(to_json()) gives back an equal DaemonConfig (`source` aside).
  std::string to_json() const;
  bool operator==(const DaemonConfig& other) const;  // ignores `source`
};

// Reads and validates `path` (at most kMaxFileBytes). Throws ave::base::core::InputError naming the file
// (and the key path) when it cannot be read, is not JSON, or any value is invalid.
DaemonConfig load_daemon_config(const std::filesystem::path& path);

// The same for text already in memory; `source` names it in errors and relative paths resolve
// against `base_dir` (absolute, or made absolute against the current directory).
DaemonConfig parse_daemon_config_text(std::string_view text, const std::string& source,
                                      const std::filesystem::path& base_dir);

// R_B_C (row-major, camera -> body) of a phone camera, for the image upright as the UI shows
// it: body frame x right, y up, z out of the screen (Android and iOS alike), camera frame x right,
// y down, z forward; a back camera looks along -z_B, a front camera along +z_B with the image
// unmirrored. screen_rotation_deg is 0, 90, 180 or 270; throws std::invalid_argument otherwise.
std::array<double, 9> phone_R_B_C(Facing facing, int screen_rotation_deg);

} // namespace ave::ingest::config
