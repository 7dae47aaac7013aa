#pragma once
// A camera as AVE's renderer, projectors and detection placement see it: pinhole intrinsics with
// optional radial distortion, and a pose T_W_C. Frames follow CONVENTIONS.md: C is x right,
// y down, z forward (OpenCV); W is the world frame (x east, y grid north, z up, metres).
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <optional>

namespace ave::world::camera {

// Pinhole intrinsics in pixels for the image as stored (after the EXIF orientation), with the
// OpenSfM/Brown two-term radial model on normalised coordinates:
//   x_d = x_u · (1 + k1·r² + k2·r⁴),  r² = x_u² + y_u²,  (x_u, y_u) = (X/Z, Y/Z).
struct CameraIntrinsics {
  int width_px = 0, height_px = 0;  // > 0
  double fx_px = 0, fy_px = 0;      // > 0
  double cx_px = 0, cy_px = 0;      // principal point; the image centre is (w/2, h/2)
  double k1 = 0, k2 = 0;            // radial distortion, dimensionless; 0 for an ideal pinhole

  // Square pixels, principal point at the centre; hfov_deg in (0, 179].
  // Throws std::invalid_argument for sizes <= 0 or hfov outside the range.
  static CameraIntrinsics from_hfov(int width_px, int height_px, double hfov_deg);

  double hfov_deg() const;  // of the undistorted pinhole
  double vfov_deg() const;
  bool has_distortion() const { return k1 != 0.0 || k2 != 0.0; }

  // Camera coordinates (metres, C) to pixel coordinates; nullopt when the point is not in front
  // of the camera (z <= 0). The result may lie outside the image.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_C) const;
  // Pixel coordinates to the unit ray in C through them (distortion inverted iteratively).
  Eigen::Vector3d unproject(const Eigen::Vector2d& pixel) const;

  // Normalised undistorted (x_u, y_u) -> distorted, and back (Newton iterations, |error| < 1e-12).
  Eigen::Vector2d distort(const Eigen::Vector2d& undistorted) const;
  Eigen::Vector2d undistort(const Eigen::Vector2d& distorted) const;

  // The same camera for an image scaled to width_px x height_px (e.g. a downsampled photo).
  CameraIntrinsics scaled_to(int width_px, int height_px) const;
};

// T_W_C: rotation camera -> world and the camera centre in W.
struct CameraPose {
  Eigen::Quaterniond q_W_C = Eigen::Quaterniond::Identity();  // Hamilton, unit
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();

  Eigen::Vector3d to_camera(const Eigen::Vector3d& p_W) const { return q_W_C.conjugate() * (p_W - p_W_m); }
  Eigen::Vector3d to_world(const Eigen::Vector3d& p_C) const { return q_W_C * p_C + p_W_m; }
  Eigen::Vector3d optical_axis_W() const { return q_W_C * Eigen::Vector3d::UnitZ(); }
};

// Yaw, pitch and roll as people give them (CONVENTIONS.md): yaw clockwise from TRUE north, pitch
// positive up, roll positive clockwise seen from behind the camera; degrees. Yaw 0, pitch 0,
// roll 0 is a level camera looking true north with its image x axis to the east.
struct PeopleAngles {
  double yaw_deg = 0, pitch_deg = 0, roll_deg = 0;
};

// q_W_C from people's angles at a point whose meridian convergence is `grid_convergence_rad`
// (WorldFrame::grid_convergence_rad: subtract it from a true bearing to get a grid bearing).
Eigen::Quaterniond rotation_from_people_angles(const PeopleAngles& angles, double grid_convergence_rad);
// The inverse; at pitch ±90° the split between yaw and roll is arbitrary (roll is set to 0).
PeopleAngles people_angles_from_rotation(const Eigen::Quaterniond& q_W_C, double grid_convergence_rad);

// Azimuth of the optical axis, degrees clockwise from GRID north in [0, 360), and its elevation,
// degrees above the horizontal plane of W.
struct AxisDirection {
  double azimuth_grid_deg = 0, elevation_deg = 0;
};
AxisDirection optical_axis_direction(const CameraPose& pose);

} // namespace ave::world::camera
