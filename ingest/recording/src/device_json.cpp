// DeviceMessage payloads <-> the JSON of their channels, and the JSON Schemas Foxglove reads.
#include "base64.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/json_text.hpp"
#include "ingest/recording/device_log.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <limits>

namespace ave::ingest::recording {

using nlohmann::json;

namespace {

constexpr std::array<std::string_view, device_stream_count> stream_names = {"hello", "gyro", "accel",
                                                                            "mag",   "gnss", "camera"};

// ---- encoding ----

json num(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "Infinity" : "-Infinity";
  return v;
}

json vec3(const Eigen::Vector3d& v) { return {{"x", num(v.x())}, {"y", num(v.y())}, {"z", num(v.z())}}; }

json stamp(std::int64_t ns) {
  std::int64_t sec = ns / 1'000'000'000;
  std::int64_t nsec = ns % 1'000'000'000;
  if (nsec < 0) {
    nsec += 1'000'000'000;
    --sec;
  }
  return {{"sec", sec}, {"nsec", nsec}};
}

double finite_or_zero(double v) { return std::isfinite(v) ? v : 0.0; }

json times(const base::core::SampleTime& t) { return {{"device_ns", t.device_ns}, {"host_ns", t.host_ns}}; }

// ---- decoding ----

class Fields {
public:
  Fields(const json& j, const std::string& input, std::string_view what) : j_(j), input_(input), what_(what) {
    if (!j.is_object()) fail("", "is not a JSON object");
  }
  [[noreturn]] void fail(std::string_view key, std::string_view why) const {
    throw base::core::InputError(input_, fmt::format("{} message: field \"{}\" {}", what_, key, why));
  }
  const json& at(std::string_view key) const {
    const auto it = j_.find(key);
    if (it == j_.end()) fail(key, "is missing");
    return *it;
  }
  bool has(std::string_view key) const { return j_.contains(key); }
  std::int64_t i64(std::string_view key) const {
    const json& v = at(key);
    if (v.is_number_integer() && !(v.is_number_unsigned() && v.get<std::uint64_t>() >
                                                                 static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())))
      return v.get<std::int64_t>();
    fail(key, "is not a 64-bit integer");
  }
  std::uint64_t u64(std::string_view key) const {
    const json& v = at(key);
    if (v.is_number_unsigned()) return v.get<std::uint64_t>();
    if (v.is_number_integer() && v.get<std::int64_t>() >= 0) return static_cast<std::uint64_t>(v.get<std::int64_t>());
    fail(key, "is not an unsigned 64-bit integer");
  }
  int dim(std::string_view key) const {
    const std::int64_t v = i64(key);
    if (v < 0 || v > base::core::max_frame_dimension_px) fail(key, fmt::format("is outside 0..{}", base::core::max_frame_dimension_px));
    return static_cast<int>(v);
  }
  double f64(std::string_view key) const { return to_double(at(key), key); }
  double to_double(const json& v, std::string_view key) const {
    if (v.is_number_float()) return v.get<double>();
    if (v.is_number_unsigned()) return static_cast<double>(v.get<std::uint64_t>());
    if (v.is_number_integer()) return static_cast<double>(v.get<std::int64_t>());
    if (v.is_string()) {
      const auto& s = v.get_ref<const std::string&>();
      if (s == "NaN") return std::numeric_limits<double>::quiet_NaN();
      if (s == "Infinity") return std::numeric_limits<double>::infinity();
      if (s == "-Infinity") return -std::numeric_limits<double>::infinity();
    }
    fail(key, "is not a number");
  }
  Eigen::Vector3d vec3(std::string_view key) const {
    const json& v = at(key);
    if (!v.is_object() || !v.contains("x") || !v.contains("y") || !v.contains("z"))
      fail(key, "is not an {x, y, z} object");
    return {to_double(v["x"], key), to_double(v["y"], key), to_double(v["z"], key)};
  }
  std::string str(std::string_view key, std::size_t max_bytes) const {
    const json& v = at(key);
    if (!v.is_string()) fail(key, "is not a string");
    const auto& s = v.get_ref<const std::string&>();
    if (s.size() > max_bytes) fail(key, fmt::format("is longer than {} bytes", max_bytes));
    return s;
  }
  base::core::SampleTime times() const { return base::core::SampleTime{i64("device_ns"), i64("host_ns")}; }

private:
  const json& j_;
  const std::string& input_;
  std::string_view what_;
};

const std::string& schema_text(DeviceStream s);

} // namespace

std::string_view stream_name(DeviceStream stream) { return stream_names[static_cast<std::size_t>(stream)]; }

std::optional<DeviceStream> parse_stream(std::string_view name) {
  for (int i = 0; i < device_stream_count; ++i)
    if (stream_names[static_cast<std::size_t>(i)] == name) return static_cast<DeviceStream>(i);
  return std::nullopt;
}

DeviceStream stream_of(const base::core::DevicePayload& payload) { return static_cast<DeviceStream>(payload.index()); }

std::string device_topic(const std::string& device, DeviceStream stream) {
  std::string topic = "/";
  for (const char ch : device) {
    const auto c = static_cast<unsigned char>(ch);
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
        c == ':' || c == '-')
      topic += ch;
    else
      topic += fmt::format("%{:02X}", static_cast<unsigned>(c));
  }
  topic += '/';
  topic += stream_name(stream);
  return topic;
}

std::string_view schema_name(DeviceStream stream) {
  switch (stream) {
    case DeviceStream::hello: return "ave.DeviceHello";
    case DeviceStream::gyro: return "ave.GyroSample";
    case DeviceStream::accel: return "ave.AccelSample";
    case DeviceStream::mag: return "ave.MagSample";
    case DeviceStream::gnss: return "foxglove.LocationFix";
    case DeviceStream::camera: return "foxglove.CompressedImage";
  }
  return "";
}

const std::string& schema_json(DeviceStream stream) { return schema_text(stream); }

std::string encode_payload_json(const base::core::DeviceMessage& message) {
  const json j = std::visit(
      [&](const auto& p) -> json {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, base::core::DeviceHello>) {
          json o = times(p.t);
          o["kind"] = p.kind;
          o["make"] = p.make;
          o["model"] = p.model;
          o["serial"] = p.serial;
          o["platform"] = p.platform;
          o["config_json"] = p.config_json;
          return o;
        } else if constexpr (std::is_same_v<T, base::core::GyroSample>) {
          json o = times(p.t);
          o["omega_B_rad_s"] = vec3(p.omega_B_rad_s);
          return o;
        } else if constexpr (std::is_same_v<T, base::core::AccelSample>) {
          json o = times(p.t);
          o["f_B_m_s2"] = vec3(p.f_B_m_s2);
          return o;
        } else if constexpr (std::is_same_v<T, base::core::MagSample>) {
          json o = times(p.t);
          o["m_B_uT"] = vec3(p.m_B_uT);
          return o;
        } else if constexpr (std::is_same_v<T, base::core::GnssFix>) {
          json o = times(p.t);
          o["timestamp"] = stamp(p.t.host_ns);
          o["frame_id"] = message.device;
          o["latitude"] = finite_or_zero(p.lat_deg);
          o["longitude"] = finite_or_zero(p.lon_deg);
          o["altitude"] = finite_or_zero(p.h_ellipsoid_m);
          const double h2 = finite_or_zero(p.horizontal_accuracy_m * p.horizontal_accuracy_m);
          const double v2 = finite_or_zero(p.vertical_accuracy_m * p.vertical_accuracy_m);
          o["position_covariance"] = json::array({h2, 0.0, 0.0, 0.0, h2, 0.0, 0.0, 0.0, v2});
          o["position_covariance_type"] = 2;  // DIAGONAL_KNOWN
          o["lat_deg"] = num(p.lat_deg);
          o["lon_deg"] = num(p.lon_deg);
          o["h_ellipsoid_m"] = num(p.h_ellipsoid_m);
          o["horizontal_accuracy_m"] = num(p.horizontal_accuracy_m);
          o["vertical_accuracy_m"] = num(p.vertical_accuracy_m);
          if (p.velocity_enu_m_s) o["velocity_enu_m_s"] = vec3(*p.velocity_enu_m_s);
          o["speed_accuracy_m_s"] = num(p.speed_accuracy_m_s);
          return o;
        } else {
          static_assert(std::is_same_v<T, base::core::CameraFrame>);
          json o = times(p.timing.exposure_start);
          o["timestamp"] = stamp(p.timing.exposure_start.host_ns);
          o["frame_id"] = message.device;
          o["format"] = p.encoding;
          o["data"] = detail::base64_encode(p.data.data(), p.data.size());
          o["sequence"] = p.timing.frame_id;
          o["exposure_ns"] = p.timing.exposure_ns;
          o["width_px"] = p.width_px;
          o["height_px"] = p.height_px;
          o["fx_px"] = num(p.fx_px);
          o["fy_px"] = num(p.fy_px);
          o["cx_px"] = num(p.cx_px);
          o["cy_px"] = num(p.cy_px);
          return o;
        }
      },
      message.payload);
  return base::core::json_text(j);
}

base::core::DevicePayload decode_payload_json(DeviceStream stream, std::string_view text, const std::string& input) {
  // Bound the text before parsing: a frame's base64 plus its fields.
  constexpr std::size_t max_text = (base::core::max_frame_bytes + 2) / 3 * 4 + base::core::max_device_config_bytes * 6 + 64 * 1024;
  const std::string what(stream_name(stream));
  if (text.size() > max_text)
    throw base::core::InputError(input, fmt::format("{} message of {} bytes exceeds the limit of {}", what, text.size(), max_text));
  const json j = json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) throw base::core::InputError(input, what + " message is not valid JSON");
  const Fields f(j, input, what);
  switch (stream) {
    case DeviceStream::hello: {
      base::core::DeviceHello h;
      h.t = f.times();
      h.kind = f.str("kind", base::core::max_device_text_bytes);
      h.make = f.str("make", base::core::max_device_text_bytes);
      h.model = f.str("model", base::core::max_device_text_bytes);
      h.serial = f.str("serial", base::core::max_device_text_bytes);
      h.platform = f.str("platform", base::core::max_device_text_bytes);
      h.config_json = f.str("config_json", base::core::max_device_config_bytes);
      return h;
    }
    case DeviceStream::gyro: return base::core::GyroSample{f.times(), f.vec3("omega_B_rad_s")};
    case DeviceStream::accel: return base::core::AccelSample{f.times(), f.vec3("f_B_m_s2")};
    case DeviceStream::mag: return base::core::MagSample{f.times(), f.vec3("m_B_uT")};
    case DeviceStream::gnss: {
      base::core::GnssFix g;
      g.t = f.times();
      g.lat_deg = f.f64("lat_deg");
      g.lon_deg = f.f64("lon_deg");
      g.h_ellipsoid_m = f.f64("h_ellipsoid_m");
      g.horizontal_accuracy_m = f.f64("horizontal_accuracy_m");
      g.vertical_accuracy_m = f.f64("vertical_accuracy_m");
      if (f.has("velocity_enu_m_s")) g.velocity_enu_m_s = f.vec3("velocity_enu_m_s");
      g.speed_accuracy_m_s = f.f64("speed_accuracy_m_s");
      return g;
    }
    case DeviceStream::camera: {
      base::core::CameraFrame c;
      c.timing.exposure_start = f.times();
      c.timing.frame_id = f.u64("sequence");
      c.timing.exposure_ns = f.i64("exposure_ns");
      c.encoding = f.str("format", base::core::max_device_text_bytes);
      c.width_px = f.dim("width_px");
      c.height_px = f.dim("height_px");
      c.fx_px = f.f64("fx_px");
      c.fy_px = f.f64("fy_px");
      c.cx_px = f.f64("cx_px");
      c.cy_px = f.f64("cy_px");
      const std::string b64 = f.str("data", (base::core::max_frame_bytes + 2) / 3 * 4);
      auto bytes = detail::base64_decode(b64);
      if (!bytes) f.fail("data", "is not valid base64");
      c.data = std::move(*bytes);
      return c;
    }
  }
  throw base::core::InputError(input, "unknown stream");
}

namespace {

std::string make_schema(DeviceStream s) {
  const json num_t = {{"type", json::array({"number", "string"})},
                      {"description", "IEEE double; non-finite values as \"NaN\", \"Infinity\", \"-Infinity\""}};
  const auto vec = [&](const std::string& desc) {
    return json{{"type", "object"},
                {"description", desc},
                {"properties", {{"x", num_t}, {"y", num_t}, {"z", num_t}}},
                {"required", json::array({"x", "y", "z"})}};
  };
  const json int_t = {{"type", "integer"}};
  const json str_t = {{"type", "string"}};
  const json stamp_t = {{"type", "object"},
                        {"description", "host arrival time (CLOCK_MONOTONIC)"},
                        {"properties", {{"sec", int_t}, {"nsec", int_t}}},
                        {"required", json::array({"sec", "nsec"})}};
  json props = {{"device_ns", {{"type", "integer"}, {"description", "device clock, ns"}}},
                {"host_ns", {{"type", "integer"}, {"description", "host CLOCK_MONOTONIC at arrival, ns"}}}};
  json required = json::array({"device_ns", "host_ns"});
  std::string title;
  switch (s) {
    case DeviceStream::hello:
      title = "A device announcing itself";
      for (const char* k : {"kind", "make", "model", "serial", "platform", "config_json"}) {
        props[k] = str_t;
        required.push_back(k);
      }
      break;
    case DeviceStream::gyro:
      title = "Angular rate, body frame";
      props["omega_B_rad_s"] = vec("rad/s");
      required.push_back("omega_B_rad_s");
      break;
    case DeviceStream::accel:
      title = "Specific force, body frame";
      props["f_B_m_s2"] = vec("m/s^2 (reads +g up at rest)");
      required.push_back("f_B_m_s2");
      break;
    case DeviceStream::mag:
      title = "Magnetic flux density, body frame";
      props["m_B_uT"] = vec("microtesla");
      required.push_back("m_B_uT");
      break;
    case DeviceStream::gnss:
      title = "GNSS fix (foxglove.LocationFix fields plus AVE's)";
      props["timestamp"] = stamp_t;
      props["frame_id"] = str_t;
      props["latitude"] = {{"type", "number"}, {"description", "WGS84 degrees"}};
      props["longitude"] = {{"type", "number"}, {"description", "WGS84 degrees"}};
      props["altitude"] = {{"type", "number"}, {"description", "m above the WGS84 ellipsoid"}};
      props["position_covariance"] = {
          {"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 9}, {"maxItems", 9}};
      props["position_covariance_type"] = {{"type", "integer"}, {"enum", json::array({0, 1, 2, 3})}};
      for (const char* k : {"lat_deg", "lon_deg", "h_ellipsoid_m", "horizontal_accuracy_m", "vertical_accuracy_m",
                            "speed_accuracy_m_s"}) {
        props[k] = num_t;
        required.push_back(k);
      }
      props["velocity_enu_m_s"] = vec("east-north-up velocity, m/s (absent when not reported)");
      for (const char* k : {"timestamp", "frame_id", "latitude", "longitude", "altitude"}) required.push_back(k);
      break;
    case DeviceStream::camera:
      title = "Encoded camera image (foxglove.CompressedImage fields plus AVE's)";
      props["timestamp"] = stamp_t;
      props["frame_id"] = str_t;
      props["data"] = {{"type", "string"}, {"contentEncoding", "base64"}};
      props["format"] = {{"type", "string"}, {"description", "jpeg or png"}};
      props["sequence"] = {{"type", "integer"}, {"description", "the device's frame number"}};
      props["exposure_ns"] = int_t;
      props["width_px"] = int_t;
      props["height_px"] = int_t;
      for (const char* k : {"fx_px", "fy_px", "cx_px", "cy_px"}) props[k] = num_t;
      for (const char* k : {"timestamp", "frame_id", "data", "format", "sequence", "exposure_ns", "width_px",
                            "height_px", "fx_px", "fy_px", "cx_px", "cy_px"})
        required.push_back(k);
      break;
  }
  const json schema = {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
                       {"title", std::string(schema_name(s))},
                       {"description", title},
                       {"type", "object"},
                       {"properties", props},
                       {"required", required}};
  return base::core::json_text(schema);
}

const std::string& schema_text(DeviceStream s) {
  static const std::array<std::string, device_stream_count> texts = [] {
    std::array<std::string, device_stream_count> t;
    for (int i = 0; i < device_stream_count; ++i) t[static_cast<std::size_t>(i)] = make_schema(static_cast<DeviceStream>(i));
    return t;
  }();
  return texts[static_cast<std::size_t>(s)];
}

} // namespace
} // namespace ave::ingest::recording
