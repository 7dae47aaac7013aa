#include "ave/app/scene/opensfm.hpp"

#include "ave/base/core/error.hpp"

#include <GeographicLib/LocalCartesian.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>

namespace ave::app::scene {
namespace {

using nlohmann::json;

Eigen::Vector3d vec3(const json& j, const std::string& what, const std::string& file) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    throw base::core::InputError(file, what + " is not an array of 3 numbers");
  Eigen::Vector3d v(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
  if (!v.allFinite()) throw base::core::InputError(file, what + " is not finite");
  return v;
}

double number(const json& j, const char* key, const std::string& where, const std::string& file) {
  if (!j.contains(key) || !j[key].is_number()) throw base::core::InputError(file, fmt::format("{} has no number '{}'", where, key));
  const double v = j[key].get<double>();
  if (!std::isfinite(v)) throw base::core::InputError(file, fmt::format("{}.{} is not finite", where, key));
  return v;
}

// ENU at the reference → W: through geodetic coordinates, so the grid convergence and the
// projection's scale are applied exactly wherever the point is.
struct EnuToWorld {
  GeographicLib::LocalCartesian enu;
  const base::geo::WorldFrame& world;

  Eigen::Vector3d point(const Eigen::Vector3d& p_enu) const {
    double lat = 0, lon = 0, h = 0;
    enu.Reverse(p_enu.x(), p_enu.y(), p_enu.z(), lat, lon, h);
    const Eigen::Vector2d xy = world.to_local_m(base::geo::Geodetic{lat, lon});
    return {xy.x(), xy.y(), h};
  }
  // R_W_ENU at an ENU point, from the images of the ENU axes (orthonormalised: the UTM scale
  // differs from 1 by < 1e-3, which a rotation must not carry).
  Eigen::Matrix3d rotation_at(const Eigen::Vector3d& p_enu) const {
    const Eigen::Vector3d o = point(p_enu);
    Eigen::Matrix3d m;
    for (int i = 0; i < 3; ++i) m.col(i) = point(p_enu + Eigen::Vector3d::Unit(i)) - o;
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
    return svd.matrixU() * svd.matrixV().transpose();
  }
};

} // namespace

OpenSfmReconstruction read_opensfm(const std::filesystem::path& json_path, const base::geo::WorldFrame& world) {
  const std::string file = json_path.string();
  std::ifstream in(json_path);
  if (!in) throw base::core::InputError(file, "cannot be opened");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    throw base::core::InputError(file, std::string("is not JSON: ") + e.what());
  }
  if (!doc.is_array() || doc.empty() || !doc[0].is_object())
    throw base::core::InputError(file, "is not an OpenSfM reconstruction list");
  const json& r = doc[0];
  if (!r.contains("reference_lla") || !r["reference_lla"].is_object()) throw base::core::InputError(file, "has no reference_lla");
  if (!r.contains("cameras") || !r["cameras"].is_object()) throw base::core::InputError(file, "has no cameras");
  if (!r.contains("shots") || !r["shots"].is_object()) throw base::core::InputError(file, "has no shots");

  OpenSfmReconstruction out;
  const json& ref = r["reference_lla"];
  out.reference = {number(ref, "latitude", "reference_lla", file), number(ref, "longitude", "reference_lla", file)};
  out.reference_altitude_m = number(ref, "altitude", "reference_lla", file);
  if (std::abs(out.reference.lat_deg) > 90 || std::abs(out.reference.lon_deg) > 180)
    throw base::core::InputError(file, "reference_lla is outside the valid latitude/longitude range");
  const EnuToWorld to_world{GeographicLib::LocalCartesian(out.reference.lat_deg, out.reference.lon_deg, out.reference_altitude_m),
                            world};

  for (const auto& [name, shot] : r["shots"].items()) {
    const std::string where = "shot " + name;
    if (!shot.is_object() || !shot.contains("camera") || !shot["camera"].is_string())
      throw base::core::InputError(file, where + " has no camera");
    const std::string camera_name = shot["camera"].get<std::string>();
    if (!r["cameras"].contains(camera_name)) throw base::core::InputError(file, where + " names an unknown camera " + camera_name);
    const json& cam = r["cameras"][camera_name];
    const std::string projection = cam.value("projection_type", std::string("perspective"));
    if (projection != "perspective")
      throw base::core::InputError(file, fmt::format("camera {} has projection '{}'; only perspective is supported", camera_name, projection));
    const double w = number(cam, "width", camera_name, file), h = number(cam, "height", camera_name, file);
    const double focal = number(cam, "focal", camera_name, file);
    if (!(w >= 1 && h >= 1 && w <= 100000 && h <= 100000 && focal > 0))
      throw base::core::InputError(file, "camera " + camera_name + " has an invalid size or focal length");

    OpenSfmShot s;
    s.name = name;
    s.intrinsics.width_px = static_cast<int>(w);
    s.intrinsics.height_px = static_cast<int>(h);
    s.intrinsics.fx_px = s.intrinsics.fy_px = focal * std::max(w, h);
    s.intrinsics.cx_px = 0.5 * w;
    s.intrinsics.cy_px = 0.5 * h;
    s.intrinsics.k1 = cam.contains("k1") ? number(cam, "k1", camera_name, file) : 0.0;
    s.intrinsics.k2 = cam.contains("k2") ? number(cam, "k2", camera_name, file) : 0.0;

    const Eigen::Vector3d rvec = vec3(shot.value("rotation", json()), where + ".rotation", file);
    const Eigen::Vector3d t = vec3(shot.value("translation", json()), where + ".translation", file);
    const double angle = rvec.norm();
    const Eigen::Matrix3d R_C_ENU =
        angle > 0 ? Eigen::AngleAxisd(angle, rvec / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    const Eigen::Vector3d centre_enu = -R_C_ENU.transpose() * t;
    s.pose_W.p_W_m = to_world.point(centre_enu);
    s.pose_W.q_W_C = Eigen::Quaterniond(to_world.rotation_at(centre_enu) * R_C_ENU.transpose()).normalized();
    if (shot.contains("capture_time") && shot["capture_time"].is_number())
      s.capture_utc_ns = static_cast<std::int64_t>(std::llround(shot["capture_time"].get<double>() * 1e9));
    if (shot.contains("gps_position")) s.gps_W_m = to_world.point(vec3(shot["gps_position"], where + ".gps_position", file));
    if (shot.contains("compass") && shot["compass"].is_object() && shot["compass"].contains("angle") &&
        shot["compass"]["angle"].is_number())
      s.compass_true_deg = shot["compass"]["angle"].get<double>();
    out.shots.push_back(std::move(s));
  }
  std::sort(out.shots.begin(), out.shots.end(), [](const OpenSfmShot& a, const OpenSfmShot& b) { return a.name < b.name; });
  if (r.contains("points") && r["points"].is_object()) {
    for (const auto& [id, p] : r["points"].items()) {
      if (p.is_object() && p.contains("coordinates"))
        out.points_W_m.push_back(to_world.point(vec3(p["coordinates"], "point " + id, file)));
    }
  }
  return out;
}

} // namespace ave::app::scene
