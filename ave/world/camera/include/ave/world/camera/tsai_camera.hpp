#pragma once
// The Tsai (1987) camera model as Reg Willson's calibration software writes it: the model of the
// PETS 2009 calibrations (../shared/data/tracking/pets09-s2l1/calibration/View_00N.xml), which
// the MOTChallenge devkit and OpenTraj use.
//
//   P_c = R·P_w + T                         (R from rx, ry, rz; T and P in millimetres)
//   X_u = f·x_c/z_c, Y_u = f·y_c/z_c        (undistorted sensor point, mm)
//   X_u = X_d·(1 + κ1·r_d²), r_d² = X_d² + Y_d²   (radial distortion on the DISTORTED radius)
//   u = X_d·s_x/d'_x + C_x, v = Y_d/d_y + C_y       (pixels), with d'_x = d_x·N_cx/N_fx
//
// AVE's side of the boundary is metres (world points, camera centre) and pixels. The camera
// frame C of this model is AVE's (x right, y down, z forward), so pose_W_C() is an ordinary
// T_W_C. Pixel coordinates are the calibration's image coordinates, unshifted: the PETS ground
// truth was made with the same convention (its check numbers are reproduced without an offset).
#include "ave/world/camera/camera_model.hpp"

#include <Eigen/Core>

#include <filesystem>
#include <optional>
#include <string>

namespace ave::world::camera {

// The calibration's numbers, in its own units.
struct TsaiParameters {
  int width_px = 0, height_px = 0;
  double ncx = 0, nfx = 0;          // sensor elements in x; pixels sampled per line in x
  double dx_mm = 0, dy_mm = 0;      // centre-to-centre distance of sensor elements
  double dpx_mm = 0, dpy_mm = 0;    // effective pixel pitch: d'_x = d_x·N_cx/N_fx, d'_y = d_y
  double focal_mm = 0;              // f
  double kappa1_per_mm2 = 0;        // κ1
  double cx_px = 0, cy_px = 0;      // principal point
  double sx = 1;                    // horizontal scale factor
  double tx_mm = 0, ty_mm = 0, tz_mm = 0;  // T: the world origin in camera coordinates
  double rx_rad = 0, ry_rad = 0, rz_rad = 0;
};

class TsaiCamera {
public:
  // Throws std::invalid_argument when sizes, f, d'_x, d'_y or s_x are not positive or a value is
  // not finite.
  explicit TsaiCamera(const TsaiParameters& parameters);

  // Reads a `<Camera><Geometry .../><Intrinsic .../><Extrinsic .../></Camera>` file. d'_x is
  // recomputed from d_x·N_cx/N_fx and must agree with the file's dpx (relative 1e-6) when it has
  // one; d'_y = d_y likewise. Throws InputError naming the file for a missing or unreadable
  // file, malformed XML, a missing element or attribute, or a value that is not a number or out
  // of range.
  static TsaiCamera from_xml_file(const std::filesystem::path& path);

  const TsaiParameters& parameters() const { return p_; }
  const std::string& name() const { return name_; }  // the <Camera name=...>, if any
  int width_px() const { return p_.width_px; }
  int height_px() const { return p_.height_px; }

  // World point (metres) to distorted pixel; nullopt when it is not in front of the camera or
  // lies outside the distortion's valid region (κ1 < 0: no distorted radius maps to it). The
  // pixel may lie outside the image.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_W_m) const;
  // The same from camera coordinates (metres, C).
  std::optional<Eigen::Vector2d> project_C(const Eigen::Vector3d& p_C_m) const;

  // Unit ray through a pixel, in W and in C. The inverse is closed form (no iteration).
  Eigen::Vector3d ray_direction_W(const Eigen::Vector2d& pixel) const;
  Eigen::Vector3d ray_direction_C(const Eigen::Vector2d& pixel) const;
  // False where the distortion folds over (κ1 < 0 and r_d ≥ 1/√(−3κ1)): such pixels are the
  // image of no ray the forward model produces.
  bool pixel_in_valid_region(const Eigen::Vector2d& pixel) const;

  Eigen::Vector3d centre_W_m() const { return centre_W_m_; }  // −Rᵀ·T, metres
  // T_W_C: q_W_C = Rᵀ, p_W_m = the centre.
  CameraPose pose_W_C() const;
  // Undistorted focal lengths in pixels, f·s_x/d'_x and f/d'_y (for sizes at the principal point).
  double fx_px() const { return p_.focal_mm * p_.sx / p_.dpx_mm; }
  double fy_px() const { return p_.focal_mm / p_.dpy_mm; }

private:
  TsaiParameters p_;
  std::string name_;
  Eigen::Matrix3d R_C_W_ = Eigen::Matrix3d::Identity();  // the model's R
  Eigen::Vector3d t_C_m_ = Eigen::Vector3d::Zero();      // T in metres
  Eigen::Vector3d centre_W_m_ = Eigen::Vector3d::Zero();
};

} // namespace ave::world::camera
