#include "ave/world/camera/camera_model.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace ave::world::camera {
namespace {

constexpr double deg = std::numbers::pi / 180.0;

// R_W_C for yaw = pitch = roll = 0: x_C east, y_C down, z_C (grid) north.
Eigen::Matrix3d level_north_camera() {
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d::UnitX();
  r.col(1) = -Eigen::Vector3d::UnitZ();
  r.col(2) = Eigen::Vector3d::UnitY();
  return r;
}

} // namespace

CameraIntrinsics CameraIntrinsics::from_hfov(int width_px, int height_px, double hfov_deg) {
  if (width_px <= 0 || height_px <= 0)
    throw std::invalid_argument("camera size must be positive");
  if (!(hfov_deg > 0.0 && hfov_deg <= 179.0))
    throw std::invalid_argument("horizontal field of view must be in (0, 179] degrees");
  CameraIntrinsics c;
  c.width_px = width_px;
  c.height_px = height_px;
  c.fx_px = c.fy_px = 0.5 * width_px / std::tan(0.5 * hfov_deg * deg);
  c.cx_px = 0.5 * width_px;
  c.cy_px = 0.5 * height_px;
  return c;
}

double CameraIntrinsics::hfov_deg() const { return 2.0 * std::atan(0.5 * width_px / fx_px) / deg; }
double CameraIntrinsics::vfov_deg() const { return 2.0 * std::atan(0.5 * height_px / fy_px) / deg; }

Eigen::Vector2d CameraIntrinsics::distort(const Eigen::Vector2d& u) const {
  const double r2 = u.squaredNorm();
  return u * (1.0 + k1 * r2 + k2 * r2 * r2);
}

Eigen::Vector2d CameraIntrinsics::undistort(const Eigen::Vector2d& d) const {
  if (!has_distortion()) return d;
  // Solve r_d = r_u (1 + k1 r_u² + k2 r_u⁴) for r_u along the same direction (the model is radial).
  const double rd = d.norm();
  if (rd == 0.0) return d;
  double ru = rd;
  for (int i = 0; i < 50; ++i) {
    const double r2 = ru * ru;
    const double f = ru * (1.0 + k1 * r2 + k2 * r2 * r2) - rd;
    const double df = 1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2;
    if (df <= 0.0) break;  // beyond the model's monotonic range; keep the last estimate
    const double step = f / df;
    ru -= step;
    if (std::abs(step) < 1e-14) break;
  }
  return d * (ru / rd);
}

std::optional<Eigen::Vector2d> CameraIntrinsics::project(const Eigen::Vector3d& p_C) const {
  if (!(p_C.z() > 0.0)) return std::nullopt;
  const Eigen::Vector2d n = distort(p_C.head<2>() / p_C.z());
  return Eigen::Vector2d(fx_px * n.x() + cx_px, fy_px * n.y() + cy_px);
}

Eigen::Vector3d CameraIntrinsics::unproject(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d d((pixel.x() - cx_px) / fx_px, (pixel.y() - cy_px) / fy_px);
  const Eigen::Vector2d u = undistort(d);
  return Eigen::Vector3d(u.x(), u.y(), 1.0).normalized();
}

CameraIntrinsics CameraIntrinsics::scaled_to(int new_width_px, int new_height_px) const {
  if (new_width_px <= 0 || new_height_px <= 0)
    throw std::invalid_argument("camera size must be positive");
  CameraIntrinsics c = *this;
  const double sx = static_cast<double>(new_width_px) / width_px;
  const double sy = static_cast<double>(new_height_px) / height_px;
  c.width_px = new_width_px;
  c.height_px = new_height_px;
  c.fx_px *= sx;
  c.fy_px *= sy;
  c.cx_px *= sx;
  c.cy_px *= sy;
  return c;
}

Eigen::Quaterniond rotation_from_people_angles(const PeopleAngles& a, double grid_convergence_rad) {
  const double yaw_grid = a.yaw_deg * deg - grid_convergence_rad;
  // Heading: clockwise seen from above is a negative turn about W's z (up).
  const Eigen::AngleAxisd heading(-yaw_grid, Eigen::Vector3d::UnitZ());
  // Pitch up turns the level north-looking axis about W's east axis (x).
  const Eigen::AngleAxisd pitch(a.pitch_deg * deg, Eigen::Vector3d::UnitX());
  // Roll clockwise seen from behind turns x_C towards y_C (down): positive about z_C.
  const Eigen::AngleAxisd roll(a.roll_deg * deg, Eigen::Vector3d::UnitZ());
  Eigen::Quaterniond q(heading.toRotationMatrix() * pitch.toRotationMatrix() * level_north_camera() *
                       roll.toRotationMatrix());
  return q.normalized();
}

PeopleAngles people_angles_from_rotation(const Eigen::Quaterniond& q_W_C, double grid_convergence_rad) {
  // R = Rz(-ψ) Rx(θ) L Rz_C(φ). The optical axis R·ez = Rz(-ψ) Rx(θ) ey gives ψ and θ.
  const Eigen::Matrix3d r = q_W_C.normalized().toRotationMatrix();
  const Eigen::Vector3d axis = r.col(2);
  PeopleAngles a;
  const double horizontal = std::hypot(axis.x(), axis.y());
  a.pitch_deg = std::atan2(axis.z(), horizontal) / deg;
  double yaw_grid = 0.0;
  if (horizontal > 1e-12) {
    yaw_grid = std::atan2(axis.x(), axis.y());
  } else {
    // Looking straight up or down: take the heading from the image's up direction (-y_C), so roll is 0.
    const Eigen::Vector3d up = -r.col(1) * (axis.z() > 0 ? 1.0 : -1.0);
    yaw_grid = std::atan2(up.x(), up.y());
  }
  const Eigen::Matrix3d unrolled =
      (Eigen::AngleAxisd(-yaw_grid, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
       Eigen::AngleAxisd(a.pitch_deg * deg, Eigen::Vector3d::UnitX()).toRotationMatrix() * level_north_camera());
  const Eigen::Matrix3d roll = unrolled.transpose() * r;  // Rz_C(φ)
  a.roll_deg = horizontal > 1e-12 ? std::atan2(roll(1, 0), roll(0, 0)) / deg : 0.0;
  double yaw_deg = (yaw_grid + grid_convergence_rad) / deg;
  yaw_deg = std::fmod(yaw_deg, 360.0);
  if (yaw_deg < 0) yaw_deg += 360.0;
  a.yaw_deg = yaw_deg;
  return a;
}

AxisDirection optical_axis_direction(const CameraPose& pose) {
  const Eigen::Vector3d axis = pose.optical_axis_W();
  AxisDirection d;
  d.elevation_deg = std::atan2(axis.z(), std::hypot(axis.x(), axis.y())) / deg;
  double az = std::atan2(axis.x(), axis.y()) / deg;
  if (az < 0) az += 360.0;
  d.azimuth_grid_deg = az;
  return d;
}

} // namespace ave::world::camera
