#include "ingest/config/config.hpp"

#include "ave/base/options/options_json.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/ip_address.hpp"
#include "ave/base/core/edit_distance.hpp"
#include "ave/base/core/json_text.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

namespace ave::ingest::config {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Enum spellings

template <typename E, std::size_t N>
struct EnumNames {
  std::array<std::pair<E, std::string_view>, N> names;
  std::string_view name(E v) const {
    for (const auto& [e, n] : names)
      if (e == v) return n;
    return "?";
  }
  std::optional<E> find(std::string_view s) const {
    for (const auto& [e, n] : names)
      if (n == s) return e;
    return std::nullopt;
  }
  std::string list() const {
    std::string out;
    for (const auto& [e, n] : names) out += (out.empty() ? "" : "|") + std::string(n);
    return out;
  }
};

constexpr EnumNames<LogLevel, 7> kLogLevels{{{{LogLevel::trace, "trace"},
                                               {LogLevel::debug, "debug"},
                                               {LogLevel::info, "info"},
                                               {LogLevel::warn, "warn"},
                                               {LogLevel::error, "error"},
                                               {LogLevel::critical, "critical"},
                                               {LogLevel::off, "off"}}}};
constexpr EnumNames<Compression, 3> kCompressions{
    {{{Compression::none, "none"}, {Compression::zstd, "zstd"}, {Compression::lz4, "lz4"}}}};
constexpr EnumNames<DeviceKind, 5> kKinds{{{{DeviceKind::phone, "phone"},
                                            {DeviceKind::rig, "rig"},
                                            {DeviceKind::imu, "imu"},
                                            {DeviceKind::camera, "camera"},
                                            {DeviceKind::gnss, "gnss"}}}};
constexpr EnumNames<Platform, 3> kPlatforms{
    {{{Platform::android, "android"}, {Platform::ios, "ios"}, {Platform::rig, "rig"}}}};
constexpr EnumNames<Facing, 2> kFacings{{{{Facing::back, "back"}, {Facing::front, "front"}}}};

// ---------------------------------------------------------------------------------------------
// Reporting with key paths

struct Ctx {
  std::string source;
  fs::path base_dir;
  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw base::core::InputError(source, path.empty() ? what : fmt::format("{}: {}", path, what));
  }
};

std::string index_path(const std::string& base, std::size_t i) { return fmt::format("{}[{}]", base, i); }

// ---------------------------------------------------------------------------------------------
// Validation helpers

bool is_loopback(const std::string& addr) { return base::core::is_loopback_literal(addr); }

bool is_ip_literal(const std::string& addr) { return base::core::parse_ip_endpoint(addr, 0).has_value(); }

bool valid_host_name(const std::string& h) {
  if (h.empty() || h.size() > 253) return false;
  if (is_ip_literal(h)) return true;
  return std::all_of(h.begin(), h.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '.';
  });
}

// POSIX portable user names as useradd/systemd-sysusers accept them.
bool valid_user_name(const std::string& u) {
  if (u.empty() || u.size() > 32) return false;
  const auto ok_first = [](char c) { return (c >= 'a' && c <= 'z') || c == '_'; };
  const auto ok_rest = [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-'; };
  return ok_first(u[0]) && std::all_of(u.begin() + 1, u.end(), ok_rest);
}

bool printable(const std::string& s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return static_cast<unsigned char>(c) >= 0x20 && c != 0x7f; });
}

void check_tcp(const Ctx& ctx, const std::string& where, const TcpEndpoint& ep) {
  if (!is_ip_literal(ep.bind)) ctx.fail(where + ".bind", fmt::format("'{}' is not an IPv4 or IPv6 address", ep.bind));
  if (ep.enabled && !is_loopback(ep.bind) && !ep.token_file)
    ctx.fail(where + ".bind", fmt::format("'{}' is not a loopback address, so token_file is required "
                                          "(anyone on the network could connect otherwise)",
                                          ep.bind));
}

// Duplicate keys are typos too; nlohmann::json keeps the last silently, so the parser callback
// tracks each open object's keys and the path to it.
class DuplicateKeyCheck {
public:
  explicit DuplicateKeyCheck(const Ctx& ctx) : ctx_(ctx) {}
  bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: frames_.push_back({false, 0, {}, {}}); break;
      case json::parse_event_t::array_start: frames_.push_back({true, 0, {}, {}}); break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!frames_.empty()) frames_.pop_back();
        element_done();
        break;
      case json::parse_event_t::key: {
        if (frames_.empty()) break;
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) ctx_.fail(path(), "duplicate key");
        break;
      }
      case json::parse_event_t::value: element_done(); break;
    }
    return true;
  }

private:
  struct Frame {
    bool array;
    std::size_t index;
    std::string key;
    std::set<std::string> keys;
  };
  void element_done() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
  }
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) p += f.array ? fmt::format("[{}]", f.index) : (p.empty() ? f.key : "." + f.key);
    return p;
  }
  const Ctx& ctx_;
  std::vector<Frame> frames_;
};


std::string octal_mode_problem(std::string_view s, std::uint32_t& mode) {
  const bool octal = (s.size() == 3 || (s.size() == 4 && s[0] == '0')) &&
                     std::all_of(s.begin(), s.end(), [](char ch) { return ch >= '0' && ch <= '7'; });
  if (!octal) return fmt::format("'{}' is not an octal mode like \"0660\"", s);
  const auto m = static_cast<std::uint32_t>(std::stoul(std::string(s), nullptr, 8));
  if ((m & 0002u) != 0) return fmt::format("'{}' is world-writable: any local user could connect", s);
  if ((m & 0600u) != 0600u) return fmt::format("'{}' must give the owner read and write (0600)", s);
  mode = m;
  return "";
}

// Identifiers (device ids, fusion groups, world names): what logs, topics and the store key on.
std::string id_problem(std::string_view s) {
  if (s.empty()) return "must not be empty";
  if (s.size() > 256 || !printable(std::string(s))) return "must be 1..256 printable characters";
  return "";
}

base::options::Fields& add_id(base::options::Fields& f, std::string_view key, std::string& id, base::options::Spec spec) {
  return f.add_text(
      key, [&id] { return id; },
      [&id](std::string_view s) {
        std::string why = id_problem(s);
        if (why.empty()) id = std::string(s);
        return why;
      },
      spec);
}

// Orthonormal rows (R R^T = I) and det +1: a reflection would mirror every projected image.
std::string rotation_problem(const std::array<double, 9>& R) {
  double worst = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double dot = 0.0;
      for (int k = 0; k < 3; ++k) dot += R[static_cast<std::size_t>(3 * a + k)] * R[static_cast<std::size_t>(3 * b + k)];
      worst = std::max(worst, std::abs(dot - (a == b ? 1.0 : 0.0)));
    }
  if (worst > 1e-6) return fmt::format("not a rotation: |R R^T - I| reaches {:.3g} (> 1e-6)", worst);
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (det < 0.0) return fmt::format("a reflection, not a rotation (det = {:.6g}, must be +1)", det);
  return "";
}

bool kind_has_imu(DeviceKind k) { return k == DeviceKind::phone || k == DeviceKind::rig || k == DeviceKind::imu; }

template <std::size_t N>
base::options::Fields& add_array(base::options::Fields& f, std::string_view key, std::array<double, N>& a,
                                 base::options::Spec spec) {
  return f.add_numbers(
      key, N, [&a] { return std::vector<double>(a.begin(), a.end()); },
      [&a](const std::vector<double>& v) { std::copy(v.begin(), v.end(), a.begin()); }, spec);
}

constexpr std::size_t kMaxVendorIds = 64;
constexpr std::size_t kMaxClasses = 1000;

} // namespace

// ---------------------------------------------------------------------------------------------
// The sections' keys (one list each: the reader, the writer and docs/CONFIG.md's table)

void TcpEndpoint::visit(base::options::Fields& f) {
  f.add("enabled", enabled, {.doc = "listen"})
      .add("bind", bind, {.min = 1, .max = 64, .doc = "an IPv4 or IPv6 address literal"})
      .add("port", port, {.min = 1, .max = 65535, .doc = "TCP port"})
      .add("token_file", token_file,
           {.doc = "clients authenticate with its content; required when enabled and bind is not loopback"});
}

void StoreConfig::visit(base::options::Fields& f) { f.add("path", path, {.doc = "the SQLite store"}); }

void RecordingConfig::visit(base::options::Fields& f) {
  f.add("enabled", enabled, {.doc = "record every device message to MCAP"})
      .add("dir", dir, {.doc = "folder of the recordings"})
      .add_enum_of("compression", compression, kCompressions.names, {.doc = "chunk compression"})
      .add("chunk_bytes", chunk_bytes,
           {.unit = "bytes", .min = static_cast<double>(kMinChunkBytes), .max = static_cast<double>(kMaxChunkBytes),
            .doc = "uncompressed size of an MCAP chunk"})
      .add("fsync_each_chunk", fsync_each_chunk, {.doc = "fsync after every chunk (durability vs. SD-card wear)"});
}

void PublishConfig::visit(base::options::Fields& f) {
  f.add("socket", socket, {.doc = "the local (Unix) socket viewers connect to"})
      .add_text(
          "socket_mode", [this] { return fmt::format("{:04o}", socket_mode); },
          [this](std::string_view s) { return octal_mode_problem(s, socket_mode); },
          {.unit = "octal", .doc = "its permission bits; must include 0600, never world-writable"})
      .nest("tcp", tcp);
}

void QueuesConfig::visit(base::options::Fields& f) {
  f.add("samples_capacity", samples_capacity,
        {.unit = "messages", .min = 16, .max = static_cast<double>(kMaxSamples), .doc = "sample messages waiting for fusion"})
      .add("frame_bytes_capacity", frame_bytes_capacity,
           {.unit = "bytes", .min = static_cast<double>(kMinFrameBytes), .max = static_cast<double>(kMaxFrameBytes),
            .doc = "frame bytes waiting for fusion"})
      .add("subscriber_capacity", subscriber_capacity,
           {.unit = "messages", .min = 1, .max = static_cast<double>(kMaxSubscriber), .doc = "messages queued per subscriber"});
}

void DetectionConfig::visit(base::options::Fields& f) {
  f.add("enabled", enabled, {.doc = "run the detection stage (default: true when models.detector is given)"})
      .add("model", model, {.doc = "detector model (.weights with .cfg, .cfg or .onnx); default models.detector, else HOG"})
      .add("workers", workers, {.unit = "threads", .min = 1, .max = kMaxWorkers, .doc = "detector threads"})
      .add("queue_capacity", queue_capacity, {.unit = "frames", .min = 1, .max = kMaxQueue, .doc = "frames waiting for a worker"})
      .add_texts(
          "classes", [this] { return classes; }, [this] { classes.clear(); },
          [this](std::string_view label) -> std::string {
            if (label.empty() || label.size() > 256 || !printable(std::string(label))) return "must be 1..256 printable characters";
            if (std::find(classes.begin(), classes.end(), label) != classes.end()) return fmt::format("'{}' is listed twice", label);
            if (classes.size() >= kMaxClasses) return fmt::format("at most {} classes are allowed", kMaxClasses);
            classes.emplace_back(label);
            return "";
          },
          {.doc = "labels to keep (≤ 1000, each 1..256 printable characters, no duplicates); empty: every class"})
      .add("confidence", confidence, {.min = 0, .max = 1, .doc = "detector confidence threshold"})
      .nest("tracker", tracker);
}

void WorldCache::visit(base::options::Fields& f) {
  f.add("cache", cache, {.doc = "a prebuilt world: an .aveworld file (ave world build)", .required = true});
  add_id(f, "name", name, {.doc = "the world's name (1..256 printable characters); default: the file name without extension"});
}

void WorldAnchor::visit(base::options::Fields& f) {
  f.add("lat_deg", lat_deg, {.unit = "deg", .min = -90, .max = 90, .doc = "latitude of W's origin, WGS84", .required = true})
      .add("lon_deg", lon_deg, {.unit = "deg", .min = -180, .max = 180, .doc = "longitude of W's origin", .required = true})
      .add("h_msl_m", h_msl_m, {.unit = "m", .min = -500, .max = 9000, .doc = "orthometric (EGM96) height of W's origin"});
}

void V4l2Source::visit(base::options::Fields& f) {
  add_id(f, "device_id", device_id, {.doc = "the id its messages carry; unique among all sources", .required = true});
  f.add_text(
       "path", [this] { return path.string(); },
       [this](std::string_view s) -> std::string {
         if (s.empty() || s.front() != '/') return "must be an absolute device path";
         path = fs::path(s).lexically_normal();
         return "";
       },
       {.doc = "absolute device node (/dev/video0, better /dev/v4l/by-id/...)", .required = true})
      .add("width_px", width_px, {.unit = "px", .min = 1, .max = 16384, .doc = "image width"})
      .add("height_px", height_px, {.unit = "px", .min = 1, .max = 16384, .doc = "image height"})
      .add("fps", fps, {.unit = "Hz", .min = 0, .max = 1000, .doc = "frame rate", .above_min = true})
      .add_text(
          "format", [this] { return format; },
          [this](std::string_view s) -> std::string {
            if (s.size() != 4 || !printable(std::string(s)))
              return fmt::format("'{}' is not a fourcc (4 printable characters, e.g. MJPG, YUYV)", s);
            format = std::string(s);
            return "";
          },
          {.doc = "a V4L2 fourcc: 4 printable characters (MJPG, YUYV, NV12)"});
}

void LibcameraSource::visit(base::options::Fields& f) {
  add_id(f, "device_id", device_id, {.doc = "unique among all sources", .required = true});
  f.add("camera", camera, {.min = 1, .max = 4096, .doc = "the libcamera camera id (cam --list)", .required = true})
      .add("width_px", width_px, {.unit = "px", .min = 1, .max = 16384, .doc = "image width"})
      .add("height_px", height_px, {.unit = "px", .min = 1, .max = 16384, .doc = "image height"});
}

void GpsdSource::visit(base::options::Fields& f) {
  add_id(f, "device_id", device_id, {.doc = "unique among all sources", .required = true});
  f.add_text(
       "host", [this] { return host; },
       [this](std::string_view s) -> std::string {
         if (!valid_host_name(std::string(s))) return fmt::format("'{}' is not a host name or address", s);
         host = std::string(s);
         return "";
       },
       {.doc = "host name or address of gpsd"})
      .add("port", port, {.min = 1, .max = 65535, .doc = "gpsd's TCP port"});
}

void AoaSource::visit(base::options::Fields& f) {
  f.add("enabled", enabled, {.doc = "Android phones over USB (Android Open Accessory)"})
      .add_texts(
          "vendor_ids",
          [this] {
            std::vector<std::string> hex;
            for (const std::uint16_t v : vendor_ids) hex.push_back(fmt::format("{:04x}", v));
            return hex;
          },
          [this] { vendor_ids.clear(); },
          [this](std::string_view s) -> std::string {
            const bool hex4 = s.size() == 4 && std::all_of(s.begin(), s.end(), [](char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; });
            if (!hex4) return fmt::format("expected a 4-digit hex USB vendor id like \"18d1\", got \"{}\"", s);
            if (vendor_ids.size() >= kMaxVendorIds) return fmt::format("at most {} vendor ids are allowed", kMaxVendorIds);
            const auto id = static_cast<std::uint16_t>(std::stoul(std::string(s), nullptr, 16));
            if (std::find(vendor_ids.begin(), vendor_ids.end(), id) != vendor_ids.end())
              return fmt::format("vendor id {:04x} is listed twice", id);
            vendor_ids.push_back(id);
            return "";
          },
          {.doc = "USB vendors (≤ 64 four-digit hex ids, no repeats) switched into accessory mode; keep in step with "
                  "systemd/70-aved.rules"});
}

void SourcesConfig::visit(base::options::Fields& f) {
  f.nest("tcp", tcp)
      .nest("aoa", aoa)
      .add("hid.enabled", hid_enabled, {.doc = "HID sensor hubs (hidraw)"})
      .add_list("v4l2", v4l2, {.max = DaemonConfig::kMaxListEntries, .doc = "V4L2 cameras"})
      .add_list("libcamera", libcamera, {.max = DaemonConfig::kMaxListEntries, .doc = "libcamera cameras"})
      .add_list("gpsd", gpsd, {.max = DaemonConfig::kMaxListEntries, .doc = "GNSS receivers through gpsd"});
}

void PhoneMount::visit(base::options::Fields& f) {
  f.add_enum_of("facing", facing, kFacings.names, {.doc = "which camera"})
      .add("screen_rotation", screen_rotation_deg,
           {.unit = "deg", .min = 0, .max = 270,
            .doc = "0, 90, 180 or 270: how far the UI is rotated clockwise from the natural orientation"});
}

std::vector<base::options::Form<std::optional<Extrinsics>>> Extrinsics::forms() {
  using Target = std::optional<Extrinsics>;
  auto mount_form = [](Platform p) {
    return base::options::Form<Target>{
        std::string(to_string(p)), [p](const Target& e) { return e && e->mount && e->mount->platform == p; },
        [p](Target& e) {
          e = Extrinsics{};
          e->mount = PhoneMount{.platform = p};
        },
        [p](Target& e, base::options::Fields& f) { f.nest(to_string(p), *e->mount); }};
  };
  return {{"matrix", [](const Target& e) { return e && !e->mount; }, [](Target& e) { e = Extrinsics{}; },
           [](Target& e, base::options::Fields& f) {
             add_array(f, "R_B_C", e->R_B_C,
                       {.doc = "p_B = R_B_C p_C + t_B_C_m, row-major; a proper rotation (rows orthonormal to 1e-6, det +1)",
                        .required = true});
             add_array(f, "t_B_C_m", e->t_B_C_m, {.unit = "m", .min = -100, .max = 100, .doc = "camera centre in the body frame"});
           }},
          mount_form(Platform::android),
          mount_form(Platform::ios)};
}

void Intrinsics::visit(base::options::Fields& f) {
  f.add("width_px", width_px, {.unit = "px", .min = 1, .max = 65535, .doc = "image width as stored", .required = true})
      .add("height_px", height_px, {.unit = "px", .min = 1, .max = 65535, .doc = "image height as stored", .required = true})
      .add("fx_px", fx_px, {.unit = "px", .min = 1e-3, .max = 1e6, .doc = "focal length along x", .required = true})
      .add("fy_px", fy_px, {.unit = "px", .min = 1e-3, .max = 1e6, .doc = "focal length along y", .required = true})
      .add("cx_px", cx_px, {.unit = "px", .min = 0, .max = 65535, .doc = "principal point x, ≤ width_px", .required = true})
      .add("cy_px", cy_px, {.unit = "px", .min = 0, .max = 65535, .doc = "principal point y, ≤ height_px", .required = true})
      .add("k1", k1, {.min = -10, .max = 10, .doc = "radial distortion, r² term"})
      .add("k2", k2, {.min = -10, .max = 10, .doc = "radial distortion, r⁴ term"});
}

void DeviceConfig::visit(base::options::Fields& f) {
  add_id(f, "id", id, {.doc = "the device's serial or bus path (1..256 printable characters); unique", .required = true});
  f.add_enum_of("kind", kind, kKinds.names, {.doc = "what it is", .required = true})
      .add_optional_enum_of("platform", platform, kPlatforms.names,
                            {.doc = "body-frame convention (docs/SENSOR_AXES.md); required for a phone (android or ios), "
                                    "a rig's defaults to rig"});
  add_id(f, "fusion_group", fusion_group, {.doc = "devices in one group feed one pose estimator; default: the device's id"});
  f.add("imu", imu, {.doc = "this device's IMU drives its group (at most one per group); default: true for phone, rig, imu"})
      .add_choice("extrinsics", extrinsics, Extrinsics::forms(), true, {.doc = "camera to body: a matrix or a phone mount"})
      .add_optional("intrinsics", intrinsics, {.doc = "pinhole and two radial terms, for the image as stored"})
      .nest("clock", clock);
}

void DaemonConfig::visit(base::options::Fields& f) {
  f.add("user", user, {.min = 1, .doc = "service account (a valid user name); never root"})
      .add_enum_of("log_level", log_level, kLogLevels.names, {.doc = "least severe message logged"})
      .nest("store", store)
      .nest("recording", recording)
      .nest("publish", publish)
      .add("geoid.grid", geoid_grid, {.doc = "EGM96 undulation grid (NOAA GTX); default PROJ's egm96_15.gtx"})
      .add("models.detector", detector_model, {.doc = "object detector model; giving it enables detection"})
      .nest("detection", detection)
      .nest("queues", queues)
      .add_choice("world", world,
                  {base::options::variant_form<WorldCache, WorldConfig>("cache"),
                   base::options::variant_form<WorldAnchor, WorldConfig>("anchor", "anchor")},
                  true, {.doc = "the world frame W: a prebuilt world, or an anchor"})
      .nest("sources", sources)
      .add_list("devices", devices, {.max = kMaxListEntries, .doc = "what aved knows of each device ahead of time"});
}

std::string_view to_string(LogLevel v) { return kLogLevels.name(v); }
std::string_view to_string(Compression v) { return kCompressions.name(v); }
std::string_view to_string(DeviceKind v) { return kKinds.name(v); }
std::string_view to_string(Platform v) { return kPlatforms.name(v); }
std::string_view to_string(Facing v) { return kFacings.name(v); }

std::vector<std::uint16_t> AoaSource::default_vendor_ids() {
  // Google, Samsung, Motorola, LG, Sony, HTC, Huawei, Xiaomi, OnePlus, OPPO/Realme, vivo,
  // Asus, Lenovo, ZTE, Nokia (HMD), Fairphone, Qualcomm reference designs.
  return {0x18d1, 0x04e8, 0x22b8, 0x1004, 0x0fce, 0x0bb4, 0x12d1, 0x2717, 0x2a70,
          0x22d9, 0x2d95, 0x0b05, 0x17ef, 0x19d2, 0x2e04, 0x2ae5, 0x05c6};
}

bool operator==(const DeviceConfig& a, const DeviceConfig& b) {
  return a.id == b.id && a.kind == b.kind && a.platform == b.platform && a.fusion_group == b.fusion_group &&
         a.imu == b.imu && a.extrinsics == b.extrinsics && a.intrinsics == b.intrinsics &&
         a.clock.to_string() == b.clock.to_string();
}

bool DetectionConfig::operator==(const DetectionConfig& o) const {
  return enabled == o.enabled && model == o.model && workers == o.workers && queue_capacity == o.queue_capacity &&
         classes == o.classes && confidence == o.confidence && tracker.to_json() == o.tracker.to_json();
}

bool DaemonConfig::operator==(const DaemonConfig& o) const {
  return user == o.user && log_level == o.log_level && store == o.store && recording == o.recording &&
         publish == o.publish && world == o.world && geoid_grid == o.geoid_grid &&
         detector_model == o.detector_model && detection == o.detection && queues == o.queues && sources == o.sources && devices == o.devices;
}

const DeviceConfig* DaemonConfig::find_device(std::string_view id) const {
  for (const DeviceConfig& d : devices)
    if (d.id == id) return &d;
  return nullptr;
}

std::array<double, 9> phone_R_B_C(Facing facing, int screen_rotation_deg) {
  if (screen_rotation_deg != 0 && screen_rotation_deg != 90 && screen_rotation_deg != 180 && screen_rotation_deg != 270)
    throw std::invalid_argument(fmt::format("screen rotation {} is not 0, 90, 180 or 270", screen_rotation_deg));
  // Upright image in the natural orientation: back camera x_C = x_B, y_C = -y_B, z_C = -z_B;
  // front camera (unmirrored) x_C = -x_B, y_C = -y_B, z_C = z_B. A UI rotated clockwise by r
  // (the device turned counter-clockwise by r) turns the image axes by -r about z_B.
  const double sx = facing == Facing::back ? 1.0 : -1.0;
  const double sz = facing == Facing::back ? -1.0 : 1.0;
  const int quarter = screen_rotation_deg / 90;
  const double c = quarter == 0 ? 1.0 : (quarter == 2 ? -1.0 : 0.0);
  const double s = quarter == 1 ? -1.0 : (quarter == 3 ? 1.0 : 0.0);  // sin(-r)
  // Rz(-r) * diag(sx, -1, sz)
  return {c * sx, s, 0.0,  //
          s * sx, -c, 0.0, //
          0.0, 0.0, sz};
}

namespace {

void check_world(const Ctx& ctx, WorldConfig& world) {
  auto* w = std::get_if<WorldCache>(&world);
  if (!w) return;
  if (w->cache.extension() != ".aveworld")
    ctx.fail("world.cache", fmt::format("'{}' is not an .aveworld file", w->cache.string()));
  if (w->name.empty()) w->name = w->cache.stem().string();
  if (!id_problem(w->name).empty()) ctx.fail("world.name", "must be 1..256 printable characters (give one: the file name is not)");
}

// One id, one stream: two sources claiming the same device id would interleave in one estimator.
void check_source_ids(const Ctx& ctx, const SourcesConfig& s) {
  std::vector<std::pair<std::string, std::string>> seen;
  auto claim = [&](const std::string& id, const std::string& where) {
    for (const auto& [other, other_where] : seen)
      if (other == id) ctx.fail(where, fmt::format("device_id '{}' is already used by {}", id, other_where));
    seen.emplace_back(id, where);
  };
  for (std::size_t i = 0; i < s.v4l2.size(); ++i) claim(s.v4l2[i].device_id, index_path("sources.v4l2", i) + ".device_id");
  for (std::size_t i = 0; i < s.libcamera.size(); ++i)
    claim(s.libcamera[i].device_id, index_path("sources.libcamera", i) + ".device_id");
  for (std::size_t i = 0; i < s.gpsd.size(); ++i) claim(s.gpsd[i].device_id, index_path("sources.gpsd", i) + ".device_id");
}

// A device's defaults that depend on its other keys, and the rules that join them.
void complete_device(const Ctx& ctx, const std::string& where, bool imu_given, DeviceConfig& d) {
  if (!d.platform && d.kind == DeviceKind::phone) ctx.fail(where + ".platform", "is required for a phone (android|ios)");
  if (!d.platform && d.kind == DeviceKind::rig) d.platform = Platform::rig;
  if (d.kind == DeviceKind::phone && d.platform == Platform::rig) ctx.fail(where + ".platform", "a phone's platform is android or ios");
  if (d.fusion_group.empty()) d.fusion_group = d.id;
  if (!imu_given) d.imu = kind_has_imu(d.kind);
  if (d.extrinsics && d.extrinsics->mount) {
    const PhoneMount& m = *d.extrinsics->mount;
    const std::string at = fmt::format("{}.extrinsics.{}", where, to_string(m.platform));
    if (d.platform && *d.platform != m.platform) ctx.fail(at, fmt::format("the device's platform is {}", to_string(*d.platform)));
    if (m.screen_rotation_deg % 90 != 0)
      ctx.fail(at + ".screen_rotation", fmt::format("{} is not one of 0, 90, 180, 270", m.screen_rotation_deg));
    d.extrinsics->R_B_C = phone_R_B_C(m.facing, m.screen_rotation_deg);
  } else if (d.extrinsics) {
    if (const std::string why = rotation_problem(d.extrinsics->R_B_C); !why.empty()) ctx.fail(where + ".extrinsics.R_B_C", why);
  }
  if (const auto& k = d.intrinsics) {
    if (k->cx_px > k->width_px)
      ctx.fail(where + ".intrinsics.cx_px", fmt::format("{} is out of range [0, {}] px", k->cx_px, k->width_px));
    if (k->cy_px > k->height_px)
      ctx.fail(where + ".intrinsics.cy_px", fmt::format("{} is out of range [0, {}] px", k->cy_px, k->height_px));
  }
  try {
    d.clock.validate();
  } catch (const std::invalid_argument& e) {
    ctx.fail(where + ".clock", e.what());
  }
}

} // namespace

DaemonConfig parse_daemon_config_text(std::string_view text, const std::string& source, const fs::path& base_dir) {
  Ctx ctx{source, fs::absolute(base_dir).lexically_normal()};
  if (text.size() > DaemonConfig::kMaxFileBytes)
    ctx.fail("", fmt::format("{} bytes; a configuration file is at most {} bytes", text.size(), DaemonConfig::kMaxFileBytes));
  json root;
  try {
    DuplicateKeyCheck dup(ctx);
    root = json::parse(text.begin(), text.end(), std::ref(dup));
  } catch (const json::out_of_range& e) {
    // A number JSON can write but not hold: 1e400.
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    ctx.fail("", "not valid JSON: " + what);
  } catch (const json::parse_error& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ..."
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    ctx.fail("", "not valid JSON: " + what);
  }

  DaemonConfig c;
  c.source = source;
  {
    base::options::Fields fields;
    c.visit(fields);
    base::options::from_json(fields, root, source, "", {ctx.base_dir, {}});
  }
  // Every key had its type and range checked by the one list; what follows are the rules that
  // join keys, and the defaults that depend on other keys.
  if (!valid_user_name(c.user)) ctx.fail("user", fmt::format("'{}' is not a valid user name", c.user));
  if (c.user == "root") ctx.fail("user", "aved never runs as root; use a dedicated account such as 'aved'");
  check_tcp(ctx, "publish.tcp", c.publish.tcp);
  check_tcp(ctx, "sources.tcp", c.sources.tcp);
  const auto given = [&](const json* j, const char* key) { return j && j->is_object() && j->contains(key); };
  const json* detection = given(&root, "detection") ? &root["detection"] : nullptr;
  if (!given(detection, "enabled")) c.detection.enabled = c.detector_model.has_value();
  if (c.detection.model && c.detector_model && *c.detection.model != *c.detector_model)
    ctx.fail("detection.model", fmt::format("'{}' differs from models.detector '{}'; give the model in one place",
                                            c.detection.model->string(), c.detector_model->string()));
  check_world(ctx, c.world);
  check_source_ids(ctx, c.sources);
  for (std::size_t i = 0; i < c.devices.size(); ++i) {
    const json& entry = root["devices"][i];
    DeviceConfig& d = c.devices[i];
    complete_device(ctx, index_path("devices", i), given(&entry, "imu"), d);
    for (std::size_t k = 0; k < i; ++k) {
      if (c.devices[k].id == d.id)
        ctx.fail(index_path("devices", i) + ".id", fmt::format("'{}' is already the id of devices[{}]", d.id, k));
      if (d.imu && c.devices[k].imu && c.devices[k].fusion_group == d.fusion_group)
        ctx.fail(index_path("devices", i) + ".imu", fmt::format("fusion group '{}' already takes its IMU from devices[{}] ('{}'); "
                                                                "set \"imu\": false on one of them",
                                                                d.fusion_group, k, c.devices[k].id));
    }
  }
  return c;
}

DaemonConfig load_daemon_config(const fs::path& path) {
  const std::string source = path.string();
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec || !fs::exists(status)) throw base::core::InputError(source, "cannot read: no such file");
  if (!fs::is_regular_file(status)) throw base::core::InputError(source, "not a regular file");
  const auto size = fs::file_size(path, ec);
  if (ec) throw base::core::InputError(source, fmt::format("cannot read: {}", ec.message()));
  if (size > DaemonConfig::kMaxFileBytes)
    throw base::core::InputError(source, fmt::format("{} bytes; a configuration file is at most {} bytes", size, DaemonConfig::kMaxFileBytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw base::core::InputError(source, "cannot open for reading (permission?)");
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.gcount() != static_cast<std::streamsize>(text.size())) throw base::core::InputError(source, "read failed or the file shrank");
  const fs::path dir = fs::absolute(path).parent_path();
  return parse_daemon_config_text(text, source, dir);
}

std::string DaemonConfig::to_json() const { return base::core::json_text(base::options::to_json(*this), 2) + "\n"; }

} // namespace ave::ingest::config
