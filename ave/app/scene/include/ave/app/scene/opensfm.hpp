#pragma once
// OpenSfM reconstructions (reconstruction.json): shots with their reconstructed camera poses,
// placed in an AVE world frame W. OpenSfM's frame is a topocentric ENU frame at `reference_lla`;
// a shot maps world to camera as x_cam = R·x_enu + t (R a Rodrigues vector), camera axes x right,
// y down, z forward (the same as AVE's C); focal lengths are normalised by max(width, height),
// and the perspective model's k1, k2 act on X/Z, Y/Z like CameraIntrinsics' radial terms.
#include "ave/base/geo/world_frame.hpp"
#include "ave/world/camera/camera_model.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::app::scene {

struct OpenSfmShot {
  std::string name;                   // the image's file name, e.g. "01.jpg"
  world::camera::CameraIntrinsics intrinsics;  // pixels of the full-size image
  world::camera::CameraPose pose_W;           // T_W_C in the world frame given to read_opensfm
  std::optional<std::int64_t> capture_utc_ns;
  std::optional<Eigen::Vector3d> gps_W_m;  // the shot's EXIF GPS position, in W
  std::optional<double> compass_true_deg;  // as recorded, clockwise from true north
};

struct OpenSfmReconstruction {
  base::geo::Geodetic reference;           // the ENU origin
  double reference_altitude_m = 0;   // its altitude (OpenSfM's datum: the GPS altitudes')
  std::vector<OpenSfmShot> shots;    // sorted by name
  std::vector<Eigen::Vector3d> points_W_m;  // the triangulated points, in W
};

// Reads the first reconstruction of `json_path` and converts it into `world` (ENU → geodetic
// through the WGS84 ellipsoid, then the world's UTM grid; heights stay on OpenSfM's datum, taken
// as metres above sea level). Only perspective cameras are supported. Throws ave::base::core::InputError
// naming the file when it is missing, not JSON, or lacks/garbles a field it needs.
OpenSfmReconstruction read_opensfm(const std::filesystem::path& json_path, const base::geo::WorldFrame& world);

} // namespace ave::app::scene
