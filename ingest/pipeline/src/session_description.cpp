#include "ingest/pipeline/session_description.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <charconv>

namespace ave::ingest::pipeline {
namespace {

const char* kind_name(ingest::store::DeviceKind k) { return ingest::store::to_string(k); }

ingest::store::DeviceKind kind_from(const std::string& s, const std::string& input) {
  for (auto k : {ingest::store::DeviceKind::camera, ingest::store::DeviceKind::phone, ingest::store::DeviceKind::rig, ingest::store::DeviceKind::imu,
                 ingest::store::DeviceKind::other})
    if (s == ingest::store::to_string(k)) return k;
  throw base::core::InputError(input, "unknown device kind '" + s + "'");
}

std::int64_t int_of(const std::map<std::string, std::string>& m, const std::string& key, const std::string& input) {
  const auto it = m.find(key);
  if (it == m.end()) throw base::core::InputError(input, "session metadata lacks '" + key + "'");
  std::int64_t v = 0;
  const auto* end = it->second.data() + it->second.size();
  const auto r = std::from_chars(it->second.data(), end, v);
  if (r.ec != std::errc() || r.ptr != end) throw base::core::InputError(input, "session metadata '" + key + "' is not an integer");
  return v;
}

} // namespace

nlohmann::json to_json(const DeviceSettings& s) {
  nlohmann::json j = {{"fusion_group", s.fusion_group}, {"imu", s.drives_imu}, {"kind", kind_name(s.kind)},
                      {"clock", s.clock.to_string()}};
  if (s.extrinsics) {
    std::vector<double> R, t;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R.push_back(s.extrinsics->R_B_C(r, c));
    for (int i = 0; i < 3; ++i) t.push_back(s.extrinsics->t_B_C_m[i]);
    j["extrinsics"] = {{"R_B_C", R}, {"t_B_C_m", t}};
  }
  if (s.intrinsics_fx_fy_cx_cy_px) {
    const auto& k = *s.intrinsics_fx_fy_cx_cy_px;
    j["intrinsics"] = {{"fx_px", k[0]}, {"fy_px", k[1]}, {"cx_px", k[2]}, {"cy_px", k[3]}};
  }
  return j;
}

DeviceSettings device_settings_from_json(const nlohmann::json& j, const std::string& input) {
  try {
    DeviceSettings s;
    s.fusion_group = j.value("fusion_group", std::string());
    s.drives_imu = j.value("imu", true);
    s.kind = kind_from(j.value("kind", std::string("phone")), input);
    if (j.contains("clock")) s.clock = fusion::clock::ClockModelOptions::parse(j.at("clock").get<std::string>(), input);
    if (j.contains("extrinsics")) {
      const auto R = j.at("extrinsics").at("R_B_C").get<std::vector<double>>();
      const auto t = j.at("extrinsics").at("t_B_C_m").get<std::vector<double>>();
      if (R.size() != 9 || t.size() != 3) throw base::core::InputError(input, "extrinsics need R_B_C (9 numbers) and t_B_C_m (3)");
      Eigen::Matrix3d M;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) M(r, c) = R[static_cast<std::size_t>(r * 3 + c)];
      s.extrinsics = fusion::navigation::CameraExtrinsics::from_matrix(M, Eigen::Vector3d(t[0], t[1], t[2]));
    }
    if (j.contains("intrinsics")) {
      const auto& k = j.at("intrinsics");
      s.intrinsics_fx_fy_cx_cy_px = std::array<double, 4>{k.at("fx_px").get<double>(), k.at("fy_px").get<double>(),
                                                          k.at("cx_px").get<double>(), k.at("cy_px").get<double>()};
    }
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw base::core::InputError(input, std::string("device settings: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError(input, std::string("device settings: ") + e.what());
  }
}

std::map<std::string, std::string> to_metadata(const SessionDescription& s) {
  nlohmann::json devices = nlohmann::json::object();
  for (const auto& [id, d] : s.devices) devices[id] = to_json(d);
  const auto& w = s.world;
  const nlohmann::json world = {{"name", w.name},         {"anchor_lat_deg", w.anchor_lat_deg}, {"anchor_lon_deg", w.anchor_lon_deg},
                                {"anchor_h_msl_m", w.anchor_h_msl_m}, {"utm_zone", w.utm_zone}, {"northern", w.northern}};
  return {{"format", "1"},
          {"clock_anchor_utc_ns", std::to_string(s.clock_anchor.utc_ns)},
          {"clock_anchor_host_ns", std::to_string(s.clock_anchor.host_ns)},
          {"world", world.dump()},
          {"devices", devices.dump()},
          {"label", s.label}};
}

SessionDescription session_from_metadata(const std::map<std::string, std::string>& m, const std::string& input) {
  SessionDescription s;
  if (const auto it = m.find("format"); it == m.end() || it->second != "1")
    throw base::core::InputError(input, "session metadata has no supported 'format' (expected 1)");
  s.clock_anchor.utc_ns = int_of(m, "clock_anchor_utc_ns", input);
  s.clock_anchor.host_ns = int_of(m, "clock_anchor_host_ns", input);
  if (const auto it = m.find("label"); it != m.end()) s.label = it->second;
  try {
    const auto world_it = m.find("world");
    if (world_it == m.end()) throw base::core::InputError(input, "session metadata lacks 'world'");
    const auto w = nlohmann::json::parse(world_it->second);
    s.world.name = w.at("name").get<std::string>();
    s.world.anchor_lat_deg = w.at("anchor_lat_deg").get<double>();
    s.world.anchor_lon_deg = w.at("anchor_lon_deg").get<double>();
    s.world.anchor_h_msl_m = w.at("anchor_h_msl_m").get<double>();
    s.world.utm_zone = w.at("utm_zone").get<int>();
    s.world.northern = w.at("northern").get<bool>();
    if (!(std::abs(s.world.anchor_lat_deg) <= 90 && std::abs(s.world.anchor_lon_deg) <= 180) || s.world.utm_zone < 0 ||
        s.world.utm_zone > 60)
      throw base::core::InputError(input, "session metadata: world anchor or zone out of range");
    if (const auto it = m.find("devices"); it != m.end()) {
      const auto d = nlohmann::json::parse(it->second);
      if (!d.is_object()) throw base::core::InputError(input, "session metadata: 'devices' is not an object");
      for (const auto& [id, j] : d.items()) s.devices.emplace(id, device_settings_from_json(j, input));
    }
  } catch (const nlohmann::json::exception& e) {
    throw base::core::InputError(input, std::string("session metadata: ") + e.what());
  }
  return s;
}

} // namespace ave::ingest::pipeline
