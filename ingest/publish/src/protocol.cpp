#include "ingest/publish/protocol.hpp"

#include "ave/base/core/json_text.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <type_traits>

namespace ave::ingest::publish {
namespace {

using nlohmann::json;

// ---- encoding -------------------------------------------------------------------------------

double finite(double v, const char* what) {
  // JSON has no NaN or infinity (nlohmann would write null): refuse rather than send a value the
  // other side cannot read back.
  if (!std::isfinite(v)) throw ProtocolError(fmt::format("{} is not finite ({})", what, v));
  return v;
}

const std::string& bounded(const std::string& s, const char* what) {
  if (s.size() > max_string_bytes)
    throw ProtocolError(fmt::format("{} is {} bytes, more than {}", what, s.size(), max_string_bytes));
  return s;
}

json to_json(const Hello& h) {
  json j{{"type", "hello"},
         {"protocol_version", h.protocol_version},
         {"daemon_version", bounded(h.daemon_version, "daemon_version")},
         {"store_path", bounded(h.store_path, "store_path")}};
  if (h.world) {
    const WorldInfo& w = *h.world;
    j["world"] = json{{"name", bounded(w.name, "world.name")},
                      {"anchor_lat_deg", finite(w.anchor_lat_deg, "world.anchor_lat_deg")},
                      {"anchor_lon_deg", finite(w.anchor_lon_deg, "world.anchor_lon_deg")},
                      {"anchor_h_msl_m", finite(w.anchor_h_msl_m, "world.anchor_h_msl_m")},
                      {"utm_zone", w.utm_zone},
                      {"northern", w.northern}};
  }
  return j;
}

json to_json(const PublishedFrame& f) {
  json clocks{{"host_ns", f.host_ns}};
  if (f.device_ns) clocks["device_ns"] = *f.device_ns;
  if (f.utc_ns) clocks["utc_ns"] = *f.utc_ns;
  json p = json::array(), q = json::array();
  for (const double v : f.p_W_m) p.push_back(finite(v, "pose.p_W_m"));
  for (const double v : f.q_W_C) q.push_back(finite(v, "pose.q_W_C"));
  json pose{{"p_W_m", std::move(p)}, {"q_W_C", std::move(q)},
            {"source", bounded(f.pose_source, "pose.source")}, {"partial", f.pose_partial}};
  if (f.covariance) {
    json c = json::array();
    for (const double v : *f.covariance) c.push_back(finite(v, "pose.covariance"));
    pose["covariance"] = std::move(c);
  }
  return json{{"type", "posed_frame"},
              {"frame_id", f.frame_id},
              {"session_id", f.session_id},
              {"device", bounded(f.device, "device")},
              {"clocks", std::move(clocks)},
              {"image", json{{"path", bounded(f.image_path, "image.path")},
                             {"sha256", bounded(f.image_sha256, "image.sha256")},
                             {"width_px", f.width_px},
                             {"height_px", f.height_px},
                             {"encoding", bounded(f.encoding, "image.encoding")}}},
              {"intrinsics", json{{"fx_px", finite(f.fx_px, "intrinsics.fx_px")},
                                  {"fy_px", finite(f.fy_px, "intrinsics.fy_px")},
                                  {"cx_px", finite(f.cx_px, "intrinsics.cx_px")},
                                  {"cy_px", finite(f.cy_px, "intrinsics.cy_px")},
                                  {"k1", finite(f.k1, "intrinsics.k1")},
                                  {"k2", finite(f.k2, "intrinsics.k2")}}},
              {"pose", std::move(pose)}};
}

json to_json(const Stats& s) {
  if (s.devices.size() > max_stats_entries || s.subscribers.size() > max_stats_entries)
    throw ProtocolError(fmt::format("stats with {} devices and {} subscribers: more than {}", s.devices.size(),
                                    s.subscribers.size(), max_stats_entries));
  json devices = json::array();
  for (const DeviceCounters& d : s.devices)
    devices.push_back(json{{"device", bounded(d.device, "stats.devices.device")},
                           {"received", d.received},
                           {"accepted", d.accepted},
                           {"dropped", d.dropped}});
  json subscribers = json::array();
  for (const SubscriberCounters& c : s.subscribers)
    subscribers.push_back(json{{"id", c.id},
                               {"peer", bounded(c.peer, "stats.subscribers.peer")},
                               {"sent", c.sent},
                               {"dropped", c.dropped},
                               {"queued", c.queued}});
  return json{{"type", "stats"},
              {"host_ns", s.host_ns},
              {"devices", std::move(devices)},
              {"subscribers", std::move(subscribers)},
              {"frames_published", s.frames_published},
              {"dropped_total", s.dropped_total}};
}

json to_json(const ErrorMessage& e) {
  return json{{"type", "error"}, {"code", bounded(e.code, "error.code")}, {"reason", bounded(e.reason, "error.reason")}};
}

json to_json(const Auth& a) { return json{{"type", "auth"}, {"token", bounded(a.token, "auth.token")}}; }

json to_json(const Subscribe& s) {
  json j{{"type", "subscribe"}, {"replay", s.replay}, {"stats", s.stats}};
  if (s.devices) {
    if (s.devices->size() > max_filter_devices)
      throw ProtocolError(fmt::format("subscribe with {} devices, more than {}", s.devices->size(), max_filter_devices));
    json d = json::array();
    for (const std::string& id : *s.devices) d.push_back(bounded(id, "subscribe.devices"));
    j["devices"] = std::move(d);
  }
  return j;
}

json to_json(const UnknownMessage& u) { return json{{"type", bounded(u.type, "type")}}; }

// ---- decoding -------------------------------------------------------------------------------

const json& member(const json& obj, const char* name, const char* where) {
  const auto it = obj.find(name);
  if (it == obj.end()) throw ProtocolError(fmt::format("{}: member '{}' is missing", where, name));
  return *it;
}

const json& object_member(const json& obj, const char* name, const char* where) {
  const json& v = member(obj, name, where);
  if (!v.is_object()) throw ProtocolError(fmt::format("{}: '{}' is not an object", where, name));
  return v;
}

std::string get_string(const json& obj, const char* name, const char* where) {
  const json& v = member(obj, name, where);
  if (!v.is_string()) throw ProtocolError(fmt::format("{}: '{}' is not a string", where, name));
  const auto& s = v.get_ref<const std::string&>();
  if (s.size() > max_string_bytes)
    throw ProtocolError(fmt::format("{}: '{}' is {} bytes, more than {}", where, name, s.size(), max_string_bytes));
  return s;
}

double get_double(const json& v, const char* name, const char* where) {
  if (!v.is_number()) throw ProtocolError(fmt::format("{}: '{}' is not a number", where, name));
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw ProtocolError(fmt::format("{}: '{}' is not finite", where, name));
  return d;
}

double get_double(const json& obj, const char* name, const char* where, std::optional<double> fallback) {
  const auto it = obj.find(name);
  if (it == obj.end()) {
    if (fallback) return *fallback;
    throw ProtocolError(fmt::format("{}: member '{}' is missing", where, name));
  }
  return get_double(*it, name, where);
}

template <class Int>
Int int_value(const json& v, const char* name, const char* where) {
  // Integers only (a 1.5 frame id is an error, not a truncation), within Int's range.
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<Int>::max()))
      throw ProtocolError(fmt::format("{}: '{}' = {} is out of range", where, name, u));
    return static_cast<Int>(u);
  }
  if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    if constexpr (std::is_unsigned_v<Int>) {
      if (i < 0) throw ProtocolError(fmt::format("{}: '{}' = {} is negative", where, name, i));
      if (static_cast<std::uint64_t>(i) > static_cast<std::uint64_t>(std::numeric_limits<Int>::max()))
        throw ProtocolError(fmt::format("{}: '{}' = {} is out of range", where, name, i));
    } else {
      if (i < static_cast<std::int64_t>(std::numeric_limits<Int>::min()) ||
          i > static_cast<std::int64_t>(std::numeric_limits<Int>::max()))
        throw ProtocolError(fmt::format("{}: '{}' = {} is out of range", where, name, i));
    }
    return static_cast<Int>(i);
  }
  throw ProtocolError(fmt::format("{}: '{}' is not an integer", where, name));
}

template <class Int>
Int get_int(const json& obj, const char* name, const char* where) {
  return int_value<Int>(member(obj, name, where), name, where);
}

bool get_bool(const json& obj, const char* name, const char* where, bool fallback) {
  const auto it = obj.find(name);
  if (it == obj.end()) return fallback;
  if (!it->is_boolean()) throw ProtocolError(fmt::format("{}: '{}' is not a boolean", where, name));
  return it->get<bool>();
}

template <std::size_t N>
std::array<double, N> get_doubles(const json& obj, const char* name, const char* where) {
  const json& v = member(obj, name, where);
  if (!v.is_array() || v.size() != N)
    throw ProtocolError(fmt::format("{}: '{}' is not an array of {} numbers", where, name, N));
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = get_double(v[i], name, where);
  return out;
}

const json& array_member(const json& obj, const char* name, const char* where, std::size_t max_size) {
  const json& v = member(obj, name, where);
  if (!v.is_array()) throw ProtocolError(fmt::format("{}: '{}' is not an array", where, name));
  if (v.size() > max_size)
    throw ProtocolError(fmt::format("{}: '{}' has {} entries, more than {}", where, name, v.size(), max_size));
  return v;
}

Hello hello_from(const json& j) {
  constexpr const char* where = "hello";
  Hello h;
  h.protocol_version = get_int<int>(j, "protocol_version", where);
  h.daemon_version = get_string(j, "daemon_version", where);
  h.store_path = get_string(j, "store_path", where);
  if (const auto it = j.find("world"); it != j.end() && !it->is_null()) {
    if (!it->is_object()) throw ProtocolError("hello: 'world' is not an object");
    constexpr const char* ww = "hello.world";
    WorldInfo w;
    w.name = get_string(*it, "name", ww);
    w.anchor_lat_deg = get_double(*it, "anchor_lat_deg", ww, std::nullopt);
    w.anchor_lon_deg = get_double(*it, "anchor_lon_deg", ww, std::nullopt);
    w.anchor_h_msl_m = get_double(*it, "anchor_h_msl_m", ww, 0.0);
    w.utm_zone = get_int<int>(*it, "utm_zone", ww);
    w.northern = get_bool(*it, "northern", ww, true);
    if (w.anchor_lat_deg < -90 || w.anchor_lat_deg > 90 || w.anchor_lon_deg < -180 || w.anchor_lon_deg > 180 ||
        w.utm_zone < 0 || w.utm_zone > 60)
      throw ProtocolError("hello.world: anchor or UTM zone out of range");
    h.world = std::move(w);
  }
  return h;
}

PublishedFrame frame_from(const json& j) {
  constexpr const char* where = "posed_frame";
  PublishedFrame f;
  f.frame_id = get_int<std::int64_t>(j, "frame_id", where);
  f.session_id = get_int<std::int64_t>(j, "session_id", where);
  f.device = get_string(j, "device", where);
  const json& clocks = object_member(j, "clocks", where);
  f.host_ns = get_int<std::int64_t>(clocks, "host_ns", "posed_frame.clocks");
  if (const auto it = clocks.find("device_ns"); it != clocks.end() && !it->is_null())
    f.device_ns = int_value<std::int64_t>(*it, "device_ns", "posed_frame.clocks");
  if (const auto it = clocks.find("utc_ns"); it != clocks.end() && !it->is_null())
    f.utc_ns = int_value<std::int64_t>(*it, "utc_ns", "posed_frame.clocks");
  const json& image = object_member(j, "image", where);
  f.image_path = get_string(image, "path", "posed_frame.image");
  f.image_sha256 = get_string(image, "sha256", "posed_frame.image");
  f.width_px = get_int<int>(image, "width_px", "posed_frame.image");
  f.height_px = get_int<int>(image, "height_px", "posed_frame.image");
  f.encoding = get_string(image, "encoding", "posed_frame.image");
  const json& k = object_member(j, "intrinsics", where);
  constexpr const char* kw = "posed_frame.intrinsics";
  f.fx_px = get_double(k, "fx_px", kw, std::nullopt);
  f.fy_px = get_double(k, "fy_px", kw, std::nullopt);
  f.cx_px = get_double(k, "cx_px", kw, std::nullopt);
  f.cy_px = get_double(k, "cy_px", kw, std::nullopt);
  f.k1 = get_double(k, "k1", kw, 0.0);
  f.k2 = get_double(k, "k2", kw, 0.0);
  const json& pose = object_member(j, "pose", where);
  f.p_W_m = get_doubles<3>(pose, "p_W_m", "posed_frame.pose");
  f.q_W_C = get_doubles<4>(pose, "q_W_C", "posed_frame.pose");
  f.pose_source = get_string(pose, "source", "posed_frame.pose");
  f.pose_partial = get_bool(pose, "partial", "posed_frame.pose", false);
  if (const auto it = pose.find("covariance"); it != pose.end() && !it->is_null())
    f.covariance = get_doubles<36>(pose, "covariance", "posed_frame.pose");
  return f;
}

Stats stats_from(const json& j) {
  constexpr const char* where = "stats";
  Stats s;
  s.host_ns = get_int<std::int64_t>(j, "host_ns", where);
  s.frames_published = get_int<std::uint64_t>(j, "frames_published", where);
  s.dropped_total = get_int<std::uint64_t>(j, "dropped_total", where);
  const json& devices = array_member(j, "devices", where, max_stats_entries);
  s.devices.reserve(devices.size());
  for (const json& d : devices) {
    if (!d.is_object()) throw ProtocolError("stats.devices: an entry is not an object");
    constexpr const char* dw = "stats.devices";
    s.devices.push_back(DeviceCounters{get_string(d, "device", dw), get_int<std::uint64_t>(d, "received", dw),
                                       get_int<std::uint64_t>(d, "accepted", dw), get_int<std::uint64_t>(d, "dropped", dw)});
  }
  const json& subscribers = array_member(j, "subscribers", where, max_stats_entries);
  s.subscribers.reserve(subscribers.size());
  for (const json& c : subscribers) {
    if (!c.is_object()) throw ProtocolError("stats.subscribers: an entry is not an object");
    constexpr const char* cw = "stats.subscribers";
    s.subscribers.push_back(SubscriberCounters{get_int<std::uint64_t>(c, "id", cw), get_string(c, "peer", cw),
                                               get_int<std::uint64_t>(c, "sent", cw), get_int<std::uint64_t>(c, "dropped", cw),
                                               get_int<std::uint64_t>(c, "queued", cw)});
  }
  return s;
}

Subscribe subscribe_from(const json& j) {
  constexpr const char* where = "subscribe";
  Subscribe s;
  s.replay = get_bool(j, "replay", where, true);
  s.stats = get_bool(j, "stats", where, true);
  if (const auto it = j.find("devices"); it != j.end() && !it->is_null()) {
    const json& d = array_member(j, "devices", where, max_filter_devices);
    std::vector<std::string> ids;
    ids.reserve(d.size());
    for (const json& id : d) {
      if (!id.is_string()) throw ProtocolError("subscribe: 'devices' holds a non-string");
      const auto& text = id.get_ref<const std::string&>();
      if (text.size() > max_string_bytes) throw ProtocolError("subscribe: a device id is too long");
      ids.push_back(text);
    }
    s.devices = std::move(ids);
  }
  return s;
}

} // namespace

std::string encode(const Message& message) {
  const json j = std::visit([](const auto& m) { return to_json(m); }, message);
  const std::string body = base::core::json_text(j);
  if (body.size() > max_message_bytes)
    throw ProtocolError(fmt::format("a '{}' message of {} bytes is more than {}", type_name(message), body.size(),
                                    max_message_bytes));
  const auto n = static_cast<std::uint32_t>(body.size());
  std::string wire;
  wire.reserve(header_bytes + body.size());
  for (int i = 0; i < 4; ++i) wire.push_back(static_cast<char>((n >> (8 * i)) & 0xffu));
  wire += body;
  return wire;
}

Message decode_message(std::string_view payload) {
  if (payload.size() > max_message_bytes)
    throw ProtocolError(fmt::format("payload of {} bytes is more than {}", payload.size(), max_message_bytes));
  json j = json::parse(payload.begin(), payload.end(), nullptr, false);
  if (j.is_discarded()) throw ProtocolError("payload is not valid JSON");
  if (!j.is_object()) throw ProtocolError("payload is not a JSON object");
  const std::string type = get_string(j, "type", "message");
  try {
    if (type == "hello") return hello_from(j);
    if (type == "posed_frame") return frame_from(j);
    if (type == "stats") return stats_from(j);
    if (type == "error") return ErrorMessage{get_string(j, "code", "error"), get_string(j, "reason", "error")};
    if (type == "auth") return Auth{get_string(j, "token", "auth")};
    if (type == "subscribe") return subscribe_from(j);
  } catch (const json::exception& e) {
    // Every access above is type-checked first; this is only a last guard.
    throw ProtocolError(fmt::format("{}: {}", type, e.what()));
  }
  return UnknownMessage{type};
}

MessageReader::MessageReader(std::size_t max_payload_bytes) : max_payload_(max_payload_bytes) {}

void MessageReader::feed(const char* data, std::size_t size) {
  if (start_ > 0 && start_ >= buffer_.size() / 2) {
    buffer_.erase(0, start_);
    start_ = 0;
  }
  buffer_.append(data, size);
  // Check the lengths of every header now in, so a bad length is refused before its payload is
  // kept: at most one incomplete, valid message (<= max_payload_ + 4 bytes) plus what the caller
  // fed without draining stays buffered.
  std::size_t at = start_;
  while (at + header_bytes <= buffer_.size()) {
    std::uint32_t n = 0;
    for (std::size_t i = 0; i < 4; ++i)
      n |= static_cast<std::uint32_t>(static_cast<unsigned char>(buffer_[at + i])) << (8 * i);
    if (n == 0) throw ProtocolError("message length 0");
    if (n > max_payload_) throw ProtocolError(fmt::format("message length {} is more than {}", n, max_payload_));
    at += header_bytes + n;
  }
}

std::optional<std::string> MessageReader::next() {
  if (buffer_.size() - start_ < header_bytes) return std::nullopt;
  std::uint32_t n = 0;
  for (std::size_t i = 0; i < 4; ++i)
    n |= static_cast<std::uint32_t>(static_cast<unsigned char>(buffer_[start_ + i])) << (8 * i);
  if (buffer_.size() - start_ - header_bytes < n) return std::nullopt;
  std::string payload = buffer_.substr(start_ + header_bytes, n);
  start_ += header_bytes + n;
  if (start_ == buffer_.size()) {
    buffer_.clear();
    start_ = 0;
  }
  return payload;
}

std::optional<std::string> frame_problem(const PublishedFrame& f) {
  if (f.frame_id <= 0) return fmt::format("frame id {} is not positive", f.frame_id);
  if (f.device.empty()) return std::string("the device id is empty");
  if (f.image_path.empty() || f.image_path.front() != '/') return fmt::format("image path '{}' is not absolute", f.image_path);
  constexpr int max_side = 16384;
  if (f.width_px <= 0 || f.height_px <= 0 || f.width_px > max_side || f.height_px > max_side)
    return fmt::format("image size {}x{} is outside 1..{}", f.width_px, f.height_px, max_side);
  for (const double v : {f.fx_px, f.fy_px, f.cx_px, f.cy_px, f.k1, f.k2})
    if (!std::isfinite(v)) return std::string("an intrinsic is not finite");
  if (!(f.fx_px > 0) || !(f.fy_px > 0)) return fmt::format("focal lengths {} {} are not positive", f.fx_px, f.fy_px);
  double n2 = 0;
  for (const double v : f.q_W_C) {
    if (!std::isfinite(v)) return std::string("q_W_C is not finite");
    n2 += v * v;
  }
  if (std::abs(std::sqrt(n2) - 1.0) > 1e-6) return fmt::format("|q_W_C| = {} is not 1", std::sqrt(n2));
  for (const double v : f.p_W_m)
    if (!std::isfinite(v)) return std::string("p_W_m is not finite");
  if (f.covariance)
    for (const double v : *f.covariance)
      if (!std::isfinite(v)) return std::string("the covariance is not finite");
  return std::nullopt;
}

bool constant_time_equal(std::string_view given, std::string_view expected) {
  // Time depends on expected's length only (known to the server), never on the first difference.
  unsigned diff = given.size() == expected.size() ? 0u : 1u;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const auto g = static_cast<unsigned char>(i < given.size() ? given[i] : 0);
    diff |= static_cast<unsigned>(g ^ static_cast<unsigned char>(expected[i]));
  }
  return diff == 0;
}

const char* type_name(const Message& message) {
  struct Names {
    const char* operator()(const Hello&) const { return "hello"; }
    const char* operator()(const PublishedFrame&) const { return "posed_frame"; }
    const char* operator()(const Stats&) const { return "stats"; }
    const char* operator()(const ErrorMessage&) const { return "error"; }
    const char* operator()(const Auth&) const { return "auth"; }
    const char* operator()(const Subscribe&) const { return "subscribe"; }
    const char* operator()(const UnknownMessage&) const { return "unknown"; }
  };
  return std::visit(Names{}, message);
}

} // namespace ave::ingest::publish
