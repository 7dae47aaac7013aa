#include "ingest/config/config.hpp"

#include "ave/base/options/options_json.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/edit_distance.hpp"
#include "ave/base/core/json_text.hpp"

#include <arpa/inet.h>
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
// Reading with key paths

std::string type_name(const json& j) { return base::options::json_type(j); }

struct Ctx {
  std::string source;
  fs::path base_dir;
  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw base::core::InputError(source, path.empty() ? what : fmt::format("{}: {}", path, what));
  }
};

// An object being read: every key must be taken by one of the readers, finish() reports the rest.
class Obj {
public:
  Obj(const Ctx& ctx, const json& j, std::string path) : ctx_(ctx), j_(j), path_(std::move(path)) {
    if (!j.is_object()) ctx_.fail(path_, fmt::format("expected an object, got {}", type_name(j)));
  }

  const std::string& path() const { return path_; }
  const Ctx& ctx() const { return ctx_; }
  std::string sub(std::string_view key) const {
    return path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
  }
  bool has(std::string_view key) const { return j_.contains(std::string(key)); }

  // The value of `key`, or nullptr when absent. Marks the key as known.
  const json* get(std::string_view key) {
    known_.emplace_back(key);
    const auto it = j_.find(std::string(key));
    return it == j_.end() ? nullptr : &*it;
  }

  void boolean(std::string_view key, bool& out) {
    if (const json* v = get(key)) {
      if (!v->is_boolean()) ctx_.fail(sub(key), fmt::format("expected true or false, got {}", type_name(*v)));
      out = v->get<bool>();
    }
  }

  std::string string_value(std::string_view key, const json& v, std::size_t max_len = 4096) const {
    if (!v.is_string()) ctx_.fail(sub(key), fmt::format("expected a string, got {}", type_name(v)));
    const auto& s = v.get_ref<const std::string&>();
    if (s.size() > max_len) ctx_.fail(sub(key), fmt::format("longer than {} characters", max_len));
    if (s.find('\0') != std::string::npos) ctx_.fail(sub(key), "contains a NUL character");
    return s;
  }

  void string(std::string_view key, std::string& out, bool allow_empty = false) {
    if (const json* v = get(key)) {
      out = string_value(key, *v);
      if (!allow_empty && out.empty()) ctx_.fail(sub(key), "must not be empty");
    }
  }

  std::string required_string(std::string_view key) {
    if (!has(key)) ctx_.fail(sub(key), "is required");
    std::string s;
    string(key, s);
    return s;
  }

  template <typename E, std::size_t N>
  void enumeration(std::string_view key, const EnumNames<E, N>& names, E& out) {
    if (const json* v = get(key)) {
      const std::string s = string_value(key, *v);
      const auto e = names.find(s);
      if (!e) ctx_.fail(sub(key), fmt::format("'{}' is not one of {}", s, names.list()));
      out = *e;
    }
  }

  // A path; relative ones resolve against the configuration file's directory.
  void path(std::string_view key, fs::path& out) {
    if (const json* v = get(key)) out = resolve(key, *v);
  }
  void path(std::string_view key, std::optional<fs::path>& out) {
    if (const json* v = get(key)) out = resolve(key, *v);
  }

  void integer(std::string_view key, std::int64_t lo, std::int64_t hi, std::int64_t& out, std::string_view unit = "") {
    if (const json* v = get(key)) {
      const std::string u = unit.empty() ? "" : fmt::format(" {}", unit);
      bool ok = v->is_number_integer() || v->is_number_unsigned();
      std::int64_t x = 0;
      if (ok && v->is_number_unsigned() &&
          v->get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
        ctx_.fail(sub(key), fmt::format("{} is out of range [{}, {}]{}", v->get<std::uint64_t>(), lo, hi, u));
      if (ok) x = v->get<std::int64_t>();
      if (!ok) ctx_.fail(sub(key), fmt::format("expected an integer, got {}", v->is_number() ? base::core::json_text(*v) : type_name(*v)));
      if (x < lo || x > hi) ctx_.fail(sub(key), fmt::format("{} is out of range [{}, {}]{}", x, lo, hi, u));
      out = x;
    }
  }
  template <typename T>
  void integer_as(std::string_view key, std::int64_t lo, std::int64_t hi, T& out, std::string_view unit = "") {
    std::int64_t x = static_cast<std::int64_t>(out);
    integer(key, lo, hi, x, unit);
    out = static_cast<T>(x);
  }

  void number(std::string_view key, double lo, double hi, double& out, std::string_view unit = "") {
    if (const json* v = get(key)) out = number_value(sub(key), *v, lo, hi, unit);
  }
  double number_value(const std::string& where, const json& v, double lo, double hi, std::string_view unit = "") const {
    if (!v.is_number()) ctx_.fail(where, fmt::format("expected a number, got {}", type_name(v)));
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi)
      ctx_.fail(where, fmt::format("{} is out of range [{}, {}]{}", base::core::json_text(v), lo, hi,
                                   unit.empty() ? "" : fmt::format(" {}", unit)));
    return x;
  }

  // Reports the first key no reader asked for, with the nearest known key as a hint.
  void finish() const {
    for (const auto& [key, value] : j_.items()) {
      if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
      std::string hint;
      std::size_t best = 3;  // only suggest near misses
      for (const auto& k : known_) {
        const std::size_t d = base::core::edit_distance(key, k);
        if (d < best) {
          best = d;
          hint = fmt::format(" (did you mean '{}'?)", k);
        }
      }
      std::string known_list;
      for (const auto& k : known_) known_list += (known_list.empty() ? "" : ", ") + k;
      ctx_.fail(sub(key), fmt::format("unknown key{}; known keys here: {}", hint, known_list));
    }
  }

private:
  fs::path resolve(std::string_view key, const json& v) const {
    const std::string s = string_value(key, v);
    if (s.empty()) ctx_.fail(sub(key), "must not be empty");
    fs::path p(s);
    if (p.is_relative()) p = ctx_.base_dir / p;
    return p.lexically_normal();
  }

  const Ctx& ctx_;
  const json& j_;
  std::string path_;
  std::vector<std::string> known_;
};

// The elements of an array under `key` (absent: empty), at most `max` of them.
const json* array_of(Obj& o, std::string_view key, std::size_t max) {
  const json* v = o.get(key);
  if (!v) return nullptr;
  if (!v->is_array()) o.ctx().fail(o.sub(key), fmt::format("expected an array, got {}", type_name(*v)));
  if (v->size() > max) o.ctx().fail(o.sub(key), fmt::format("{} entries; at most {} are allowed", v->size(), max));
  return v;
}

std::string index_path(const std::string& base, std::size_t i) { return fmt::format("{}[{}]", base, i); }

// ---------------------------------------------------------------------------------------------
// Validation helpers

bool is_loopback(const std::string& addr) {
  in_addr v4{};
  if (inet_pton(AF_INET, addr.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, addr.c_str(), &v6) == 1) {
    static const in6_addr loop = IN6ADDR_LOOPBACK_INIT;
    if (std::equal(std::begin(v6.s6_addr), std::end(v6.s6_addr), std::begin(loop.s6_addr))) return true;
    // ::ffff:127.x.y.z
    const bool mapped = std::all_of(v6.s6_addr, v6.s6_addr + 10, [](std::uint8_t b) { return b == 0; }) &&
                        v6.s6_addr[10] == 0xff && v6.s6_addr[11] == 0xff;
    return mapped && v6.s6_addr[12] == 127;
  }
  return false;
}

bool is_ip_literal(const std::string& addr) {
  in_addr v4{};
  in6_addr v6{};
  return inet_pton(AF_INET, addr.c_str(), &v4) == 1 || inet_pton(AF_INET6, addr.c_str(), &v6) == 1;
}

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

void read_tcp(Obj& parent, std::string_view key, TcpEndpoint& ep) {
  const json* v = parent.get(key);
  if (!v) return;
  base::options::Fields fields;
  ep.visit(fields);
  base::options::from_json(fields, *v, parent.ctx().source, parent.sub(key), {parent.ctx().base_dir, {}});
  check_tcp(parent.ctx(), parent.sub(key), ep);
}

void read_rotation(const Ctx& ctx, const std::string& where, const json& v, std::array<double, 9>& R) {
  if (!v.is_array()) ctx.fail(where, fmt::format("expected 9 numbers, got {}", type_name(v)));
  if (v.size() != 9) ctx.fail(where, fmt::format("expected 9 numbers, got {}", v.size()));
  for (std::size_t i = 0; i < 9; ++i) {
    if (!v[i].is_number()) ctx.fail(index_path(where, i), fmt::format("expected a number, got {}", type_name(v[i])));
    R[i] = v[i].get<double>();
    if (!std::isfinite(R[i])) ctx.fail(index_path(where, i), "not a finite number");
  }
  // Orthonormal rows (R R^T = I) and det +1: a reflection would mirror every projected image.
  double worst = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double dot = 0.0;
      for (int k = 0; k < 3; ++k) dot += R[static_cast<std::size_t>(3 * a + k)] * R[static_cast<std::size_t>(3 * b + k)];
      worst = std::max(worst, std::abs(dot - (a == b ? 1.0 : 0.0)));
    }
  if (worst > 1e-6)
    ctx.fail(where, fmt::format("not a rotation: |R R^T - I| reaches {:.3g} (> 1e-6)", worst));
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (det < 0.0) ctx.fail(where, fmt::format("a reflection, not a rotation (det = {:.6g}, must be +1)", det));
}

Extrinsics read_extrinsics(Obj& parent, const json& v, std::optional<Platform> platform) {
  Obj o(parent.ctx(), v, parent.sub("extrinsics"));
  Extrinsics e;
  const bool matrix = o.has("R_B_C") || o.has("t_B_C_m");
  const bool android = o.has("android");
  const bool ios = o.has("ios");
  if (static_cast<int>(matrix) + static_cast<int>(android) + static_cast<int>(ios) != 1) {
    // Let a misspelt key be reported as such rather than as a missing form.
    for (const char* k : {"R_B_C", "t_B_C_m", "android", "ios"}) (void)o.get(k);
    o.finish();
    o.ctx().fail(o.path(), "give exactly one of {\"R_B_C\", \"t_B_C_m\"}, {\"android\": ...} or {\"ios\": ...}");
  }
  if (matrix) {
    const json* r = o.get("R_B_C");
    if (!r) o.ctx().fail(o.sub("R_B_C"), "is required with t_B_C_m");
    read_rotation(o.ctx(), o.sub("R_B_C"), *r, e.R_B_C);
    if (const json* t = o.get("t_B_C_m")) {
      if (!t->is_array() || t->size() != 3)
        o.ctx().fail(o.sub("t_B_C_m"), t->is_array() ? fmt::format("expected 3 numbers, got {}", t->size())
                                                      : fmt::format("expected 3 numbers, got {}", type_name(*t)));
      for (std::size_t i = 0; i < 3; ++i)
        e.t_B_C_m[i] = o.number_value(index_path(o.sub("t_B_C_m"), i), (*t)[i], -100.0, 100.0, "m");
    }
  } else {
    const std::string_view key = android ? "android" : "ios";
    const Platform p = android ? Platform::android : Platform::ios;
    if (platform && *platform != p)
      o.ctx().fail(o.sub(key), fmt::format("the device's platform is {}", to_string(*platform)));
    Obj m(o.ctx(), *o.get(key), o.sub(key));
    PhoneMount mount;
    mount.platform = p;
    m.enumeration("facing", kFacings, mount.facing);
    if (const json* r = m.get("screen_rotation")) {
      if (!r->is_number_integer() || (r->get<std::int64_t>() % 90) != 0 || r->get<std::int64_t>() < 0 ||
          r->get<std::int64_t>() > 270)
        m.ctx().fail(m.sub("screen_rotation"), fmt::format("{} is not one of 0, 90, 180, 270", base::core::json_text(*r)));
      mount.screen_rotation_deg = r->get<int>();
    }
    m.finish();
    e.mount = mount;
    e.R_B_C = phone_R_B_C(mount.facing, mount.screen_rotation_deg);
  }
  o.finish();
  return e;
}

Intrinsics read_intrinsics(Obj& parent, const json& v) {
  Obj o(parent.ctx(), v, parent.sub("intrinsics"));
  Intrinsics k;
  for (const char* key : {"width_px", "height_px", "fx_px", "fy_px", "cx_px", "cy_px"})
    if (!o.has(key)) o.ctx().fail(o.sub(key), "is required");
  o.integer_as("width_px", 1, 65535, k.width_px, "px");
  o.integer_as("height_px", 1, 65535, k.height_px, "px");
  o.number("fx_px", 1e-3, 1e6, k.fx_px, "px");
  o.number("fy_px", 1e-3, 1e6, k.fy_px, "px");
  o.number("cx_px", 0.0, k.width_px, k.cx_px, "px");
  o.number("cy_px", 0.0, k.height_px, k.cy_px, "px");
  o.number("k1", -10.0, 10.0, k.k1);
  o.number("k2", -10.0, 10.0, k.k2);
  o.finish();
  return k;
}

// The clock keys are ClockModelOptions' own list (visit), so the fusion module stays the one place
// that knows their types and ranges.
fusion::clock::ClockModelOptions read_clock(Obj& parent, const json& v) {
  fusion::clock::ClockModelOptions c;
  base::options::Fields fields;
  c.visit(fields);
  base::options::from_json(fields, v, parent.ctx().source, parent.sub("clock"));
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    parent.ctx().fail(parent.sub("clock"), e.what());
  }
  return c;
}

bool kind_has_imu(DeviceKind k) { return k == DeviceKind::phone || k == DeviceKind::rig || k == DeviceKind::imu; }

DeviceConfig read_device(const Ctx& ctx, const json& v, const std::string& where) {
  Obj o(ctx, v, where);
  DeviceConfig d;
  d.id = o.required_string("id");
  if (d.id.size() > 256 || !printable(d.id)) ctx.fail(o.sub("id"), "must be 1..256 printable characters");
  if (!o.has("kind")) ctx.fail(o.sub("kind"), fmt::format("is required ({})", kKinds.list()));
  o.enumeration("kind", kKinds, d.kind);
  Platform p = Platform::android;
  if (o.has("platform")) {
    o.enumeration("platform", kPlatforms, p);
    d.platform = p;
  } else {
    o.get("platform");
    if (d.kind == DeviceKind::phone) ctx.fail(o.sub("platform"), "is required for a phone (android|ios)");
    if (d.kind == DeviceKind::rig) d.platform = Platform::rig;
  }
  if (d.kind == DeviceKind::phone && d.platform == Platform::rig)
    ctx.fail(o.sub("platform"), "a phone's platform is android or ios");
  d.fusion_group = d.id;
  o.string("fusion_group", d.fusion_group);
  if (d.fusion_group.size() > 256 || !printable(d.fusion_group))
    ctx.fail(o.sub("fusion_group"), "must be 1..256 printable characters");
  d.imu = kind_has_imu(d.kind);
  o.boolean("imu", d.imu);
  if (const json* e = o.get("extrinsics")) d.extrinsics = read_extrinsics(o, *e, d.platform);
  if (const json* k = o.get("intrinsics")) d.intrinsics = read_intrinsics(o, *k);
  if (const json* c = o.get("clock")) d.clock = read_clock(o, *c);
  o.finish();
  return d;
}

std::string read_device_id(Obj& o) {
  std::string id = o.required_string("device_id");
  if (id.size() > 256 || !printable(id)) o.ctx().fail(o.sub("device_id"), "must be 1..256 printable characters");
  return id;
}

void read_sources(Obj& root, SourcesConfig& s) {
  const json* v = root.get("sources");
  if (!v) return;
  Obj o(root.ctx(), *v, "sources");
  read_tcp(o, "tcp", s.tcp);
  if (const json* a = o.get("aoa")) {
    Obj ao(o.ctx(), *a, o.sub("aoa"));
    ao.boolean("enabled", s.aoa.enabled);
    if (const json* ids = array_of(ao, "vendor_ids", 64)) {
      s.aoa.vendor_ids.clear();
      for (std::size_t i = 0; i < ids->size(); ++i) {
        const std::string where = index_path(ao.sub("vendor_ids"), i);
        const json& x = (*ids)[i];
        const bool hex4 = x.is_string() && x.get_ref<const std::string&>().size() == 4 &&
                          std::all_of(x.get_ref<const std::string&>().begin(), x.get_ref<const std::string&>().end(),
                                      [](char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; });
        if (!hex4) ao.ctx().fail(where, fmt::format("expected a 4-digit hex USB vendor id like \"18d1\", got {}", base::core::json_text(x)));
        const auto id = static_cast<std::uint16_t>(std::stoul(x.get<std::string>(), nullptr, 16));
        if (std::find(s.aoa.vendor_ids.begin(), s.aoa.vendor_ids.end(), id) != s.aoa.vendor_ids.end())
          ao.ctx().fail(where, fmt::format("vendor id {:04x} is listed twice", id));
        s.aoa.vendor_ids.push_back(id);
      }
    }
    ao.finish();
  }
  if (const json* h = o.get("hid")) {
    Obj ho(o.ctx(), *h, o.sub("hid"));
    ho.boolean("enabled", s.hid_enabled);
    ho.finish();
  }
  if (const json* list = array_of(o, "v4l2", DaemonConfig::kMaxListEntries)) {
    for (std::size_t i = 0; i < list->size(); ++i) {
      Obj e(o.ctx(), (*list)[i], index_path(o.sub("v4l2"), i));
      V4l2Source src;
      src.device_id = read_device_id(e);
      if (!e.has("path")) e.ctx().fail(e.sub("path"), "is required (e.g. /dev/video0)");
      const json* pv = e.get("path");
      src.path = e.string_value("path", *pv);
      if (!src.path.is_absolute()) e.ctx().fail(e.sub("path"), "must be an absolute device path");
      e.integer_as("width_px", 1, 16384, src.width_px, "px");
      e.integer_as("height_px", 1, 16384, src.height_px, "px");
      e.number("fps", 1e-3, 1000.0, src.fps, "Hz");
      e.string("format", src.format);
      if (src.format.size() != 4 || !printable(src.format))
        e.ctx().fail(e.sub("format"), fmt::format("'{}' is not a fourcc (4 printable characters, e.g. MJPG, YUYV)", src.format));
      e.finish();
      s.v4l2.push_back(std::move(src));
    }
  }
  if (const json* list = array_of(o, "libcamera", DaemonConfig::kMaxListEntries)) {
    for (std::size_t i = 0; i < list->size(); ++i) {
      Obj e(o.ctx(), (*list)[i], index_path(o.sub("libcamera"), i));
      LibcameraSource src;
      src.device_id = read_device_id(e);
      src.camera = e.required_string("camera");
      e.integer_as("width_px", 1, 16384, src.width_px, "px");
      e.integer_as("height_px", 1, 16384, src.height_px, "px");
      e.finish();
      s.libcamera.push_back(std::move(src));
    }
  }
  if (const json* list = array_of(o, "gpsd", DaemonConfig::kMaxListEntries)) {
    for (std::size_t i = 0; i < list->size(); ++i) {
      Obj e(o.ctx(), (*list)[i], index_path(o.sub("gpsd"), i));
      GpsdSource src;
      src.device_id = read_device_id(e);
      e.string("host", src.host);
      if (!valid_host_name(src.host)) e.ctx().fail(e.sub("host"), fmt::format("'{}' is not a host name or address", src.host));
      e.integer_as("port", 1, 65535, src.port);
      e.finish();
      s.gpsd.push_back(std::move(src));
    }
  }
  o.finish();

  // One id, one stream: two sources claiming the same device id would interleave in one estimator.
  std::vector<std::pair<std::string, std::string>> seen;
  auto claim = [&](const std::string& id, const std::string& where) {
    for (const auto& [other, other_where] : seen)
      if (other == id) root.ctx().fail(where, fmt::format("device_id '{}' is already used by {}", id, other_where));
    seen.emplace_back(id, where);
  };
  for (std::size_t i = 0; i < s.v4l2.size(); ++i) claim(s.v4l2[i].device_id, index_path("sources.v4l2", i) + ".device_id");
  for (std::size_t i = 0; i < s.libcamera.size(); ++i)
    claim(s.libcamera[i].device_id, index_path("sources.libcamera", i) + ".device_id");
  for (std::size_t i = 0; i < s.gpsd.size(); ++i) claim(s.gpsd[i].device_id, index_path("sources.gpsd", i) + ".device_id");
}

void read_world(Obj& root, WorldConfig& world) {
  const json* v = root.get("world");
  if (!v) return;
  Obj o(root.ctx(), *v, "world");
  const bool cache = o.has("cache") || o.has("name");
  const bool anchor = o.has("anchor");
  if (cache == anchor) {
    for (const char* k : {"cache", "name", "anchor"}) (void)o.get(k);
    o.finish();
    o.ctx().fail("world", "give either {\"cache\": ..., \"name\": ...} or {\"anchor\": ...}");
  }
  if (cache) {
    WorldCache w;
    if (!o.has("cache")) o.ctx().fail(o.sub("cache"), "is required with name");
    o.path("cache", w.cache);
    if (w.cache.extension() != ".aveworld")
      o.ctx().fail(o.sub("cache"), fmt::format("'{}' is not an .aveworld file", w.cache.string()));
    w.name = w.cache.stem().string();
    o.string("name", w.name);
    if (w.name.size() > 256 || !printable(w.name)) o.ctx().fail(o.sub("name"), "must be 1..256 printable characters");
    world = w;
  } else {
    Obj a(o.ctx(), *o.get("anchor"), o.sub("anchor"));
    WorldAnchor w;
    for (const char* key : {"lat_deg", "lon_deg"})
      if (!a.has(key)) a.ctx().fail(a.sub(key), "is required");
    a.number("lat_deg", -90.0, 90.0, w.lat_deg, "deg");
    a.number("lon_deg", -180.0, 180.0, w.lon_deg, "deg");
    a.number("h_msl_m", -500.0, 9000.0, w.h_msl_m, "m");
    a.finish();
    world = w;
  }
  o.finish();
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

json path_json(const fs::path& p) { return p.string(); }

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
      .add("classes", classes, {.doc = "labels to keep (1..256 printable characters each, no duplicates); empty: every class"})
      .add("confidence", confidence, {.min = 0, .max = 1, .doc = "detector confidence threshold"})
      .nest("tracker", tracker);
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
      .nest("queues", queues);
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

DaemonConfig parse_daemon_config_text(std::string_view text, const std::string& source, const fs::path& base_dir) {
  Ctx ctx{source, fs::absolute(base_dir).lexically_normal()};
  if (text.size() > DaemonConfig::kMaxFileBytes)
    ctx.fail("", fmt::format("{} bytes; a configuration file is at most {} bytes", text.size(), DaemonConfig::kMaxFileBytes));
  json root;
  try {
    DuplicateKeyCheck dup(ctx);
    root = json::parse(text.begin(), text.end(), std::ref(dup));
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
    base::options::from_json(fields, root, source, "", {ctx.base_dir, {"world", "sources", "devices"}});
  }
  if (!valid_user_name(c.user)) ctx.fail("user", fmt::format("'{}' is not a valid user name", c.user));
  if (c.user == "root") ctx.fail("user", "aved never runs as root; use a dedicated account such as 'aved'");
  check_tcp(ctx, "publish.tcp", c.publish.tcp);
  const json* detection = root.is_object() && root.contains("detection") ? &root["detection"] : nullptr;
  if (!(detection && detection->is_object() && detection->contains("enabled"))) c.detection.enabled = c.detector_model.has_value();
  if (c.detection.model && c.detector_model && *c.detection.model != *c.detector_model)
    ctx.fail("detection.model", fmt::format("'{}' differs from models.detector '{}'; give the model in one place",
                                            c.detection.model->string(), c.detector_model->string()));
  for (std::size_t i = 0; i < c.detection.classes.size(); ++i) {
    const std::string& label = c.detection.classes[i];
    if (label.empty() || label.size() > 256 || !printable(label))
      ctx.fail(index_path("detection.classes", i), "must be 1..256 printable characters");
    for (std::size_t k = 0; k < i; ++k)
      if (c.detection.classes[k] == label) ctx.fail(index_path("detection.classes", i), fmt::format("'{}' is listed twice", label));
  }
  if (c.detection.classes.size() > 1000) ctx.fail("detection.classes", fmt::format("{} entries; at most 1000 are allowed", c.detection.classes.size()));
  Obj o(ctx, root, "");
  read_world(o, c.world);
  read_sources(o, c.sources);
  if (const json* list = array_of(o, "devices", DaemonConfig::kMaxListEntries)) {
    for (std::size_t i = 0; i < list->size(); ++i) {
      const std::string where = index_path("devices", i);
      DeviceConfig d = read_device(ctx, (*list)[i], where);
      for (std::size_t k = 0; k < c.devices.size(); ++k) {
        if (c.devices[k].id == d.id)
          ctx.fail(where + ".id", fmt::format("'{}' is already the id of devices[{}]", d.id, k));
        if (d.imu && c.devices[k].imu && c.devices[k].fusion_group == d.fusion_group)
          ctx.fail(where + ".imu", fmt::format("fusion group '{}' already takes its IMU from devices[{}] ('{}'); "
                                               "set \"imu\": false on one of them",
                                               d.fusion_group, k, c.devices[k].id));
      }
      c.devices.push_back(std::move(d));
    }
  }
  return c;  // the keys of `root` were checked by from_json (the others) and the readers above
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

std::string DaemonConfig::to_json() const {
  json j = base::options::to_json(*this);
  if (const auto* w = std::get_if<WorldCache>(&world)) j["world"] = {{"cache", path_json(w->cache)}, {"name", w->name}};
  if (const auto* w = std::get_if<WorldAnchor>(&world))
    j["world"] = {{"anchor", {{"lat_deg", w->lat_deg}, {"lon_deg", w->lon_deg}, {"h_msl_m", w->h_msl_m}}}};
  json vendors = json::array();
  for (const std::uint16_t v : sources.aoa.vendor_ids) vendors.push_back(fmt::format("{:04x}", v));
  json v4l2 = json::array();
  for (const auto& s : sources.v4l2)
    v4l2.push_back({{"device_id", s.device_id}, {"path", s.path.string()}, {"width_px", s.width_px},
                    {"height_px", s.height_px}, {"fps", s.fps}, {"format", s.format}});
  json libcamera = json::array();
  for (const auto& s : sources.libcamera)
    libcamera.push_back({{"device_id", s.device_id}, {"camera", s.camera}, {"width_px", s.width_px}, {"height_px", s.height_px}});
  json gpsd = json::array();
  for (const auto& s : sources.gpsd) gpsd.push_back({{"device_id", s.device_id}, {"host", s.host}, {"port", s.port}});
  j["sources"] = {{"tcp", base::options::to_json(sources.tcp)},
                  {"aoa", {{"enabled", sources.aoa.enabled}, {"vendor_ids", vendors}}},
                  {"hid", {{"enabled", sources.hid_enabled}}},
                  {"v4l2", v4l2},
                  {"libcamera", libcamera},
                  {"gpsd", gpsd}};
  json devs = json::array();
  for (const DeviceConfig& d : devices) {
    json dj = {{"id", d.id}, {"kind", std::string(to_string(d.kind))}};
    if (d.platform) dj["platform"] = std::string(to_string(*d.platform));
    dj["fusion_group"] = d.fusion_group;
    dj["imu"] = d.imu;
    if (d.extrinsics) {
      const Extrinsics& e = *d.extrinsics;
      if (e.mount)
        dj["extrinsics"] = {{std::string(to_string(e.mount->platform)),
                             {{"facing", std::string(to_string(e.mount->facing))},
                              {"screen_rotation", e.mount->screen_rotation_deg}}}};
      else
        dj["extrinsics"] = {{"R_B_C", e.R_B_C}, {"t_B_C_m", e.t_B_C_m}};
    }
    if (d.intrinsics) {
      const Intrinsics& k = *d.intrinsics;
      dj["intrinsics"] = {{"width_px", k.width_px}, {"height_px", k.height_px}, {"fx_px", k.fx_px}, {"fy_px", k.fy_px},
                          {"cx_px", k.cx_px},       {"cy_px", k.cy_px},         {"k1", k.k1},       {"k2", k.k2}};
    }
    dj["clock"] = base::options::to_json(d.clock);
    devs.push_back(std::move(dj));
  }
  j["devices"] = devs;
  return base::core::json_text(j, 2) + "\n";
}

} // namespace ave::ingest::config
