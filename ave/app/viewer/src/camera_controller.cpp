// The viewer's camera controller; see camera_controller.hpp.
#include "ave/app/viewer/camera_controller.hpp"
#include "angle_units.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace ave::app::viewer {
namespace {

constexpr double max_orbit_elevation_rad = 89.0 * deg;
constexpr double max_look_elevation_rad = 89.5 * deg;

struct AzEl {
  double azimuth_rad, elevation_rad;
};

AzEl angles_of(const Eigen::Vector3d& d) {
  const Eigen::Vector3d n = d.normalized();
  return {std::atan2(n.x(), n.y()), std::asin(std::clamp(n.z(), -1.0, 1.0))};
}

} // namespace

Eigen::Vector3d direction_from_angles(double azimuth_grid_rad, double elevation_rad) {
  const double c = std::cos(elevation_rad);
  return {c * std::sin(azimuth_grid_rad), c * std::cos(azimuth_grid_rad), std::sin(elevation_rad)};
}

Eigen::Quaterniond look_rotation(const Eigen::Vector3d& forward_W) {
  // Clamping the elevation keeps x = forward × up well defined; a camera looking straight down
  // has no "right" that a level camera could have.
  AzEl a = angles_of(forward_W);
  a.elevation_rad = std::clamp(a.elevation_rad, -max_look_elevation_rad, max_look_elevation_rad);
  const Eigen::Vector3d z = direction_from_angles(a.azimuth_rad, a.elevation_rad);
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);  // image y points down
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return Eigen::Quaterniond(r).normalized();
}

Eigen::AlignedBox3d area_of_interest(const world::model::WorldModel& world) {
  Eigen::AlignedBox3d box;
  for (const auto& b : world.buildings)
    for (const auto& v : b.volumes)
      for (const auto& p : v.mesh.positions_m) box.extend(p);
  if (box.isEmpty() && world.terrain)
    for (const auto& p : world.terrain->positions_m) box.extend(p);
  return box;
}

CameraController::CameraController() {
  set_orbit(Eigen::Vector3d::Zero(), 300.0, 30.0 * deg, -35.0 * deg);
}

void CameraController::set_orbit(const Eigen::Vector3d& target_W, double distance_m, double azimuth_grid_rad,
                                 double elevation_rad) {
  // The eye sits opposite the viewing direction: looking at azimuth a, elevation e means the
  // eye is at target - d·dir(a, e).
  const double e = std::clamp(elevation_rad, -max_orbit_elevation_rad, max_orbit_elevation_rad);
  const Eigen::Vector3d dir = direction_from_angles(azimuth_grid_rad, e);
  target_W_ = target_W;
  pose_.p_W_m = target_W - std::max(distance_m, 0.5) * dir;
  pose_.q_W_C = look_rotation(dir);
  unlock();
}

void CameraController::orbit(double d_azimuth_rad, double d_elevation_rad) {
  const Eigen::Vector3d view = target_W_ - pose_.p_W_m;
  const double d = view.norm();
  const AzEl a = angles_of(d > 0 ? view : pose_.optical_axis_W());
  // Moving the eye up (d_elevation > 0) makes the camera look further down.
  set_orbit(target_W_, d, a.azimuth_rad + d_azimuth_rad, a.elevation_rad - d_elevation_rad);
}

void CameraController::zoom(double factor) {
  if (!(factor > 0) || !std::isfinite(factor)) throw std::invalid_argument("zoom factor must be > 0");
  const Eigen::Vector3d view = target_W_ - pose_.p_W_m;
  const double d = std::max(view.norm() * factor, 0.5);
  pose_.p_W_m = target_W_ - d * view.normalized();
  unlock();
}

void CameraController::pan(double right_m, double up_m) {
  const Eigen::Vector3d right = pose_.q_W_C * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d up = pose_.q_W_C * -Eigen::Vector3d::UnitY();
  const Eigen::Vector3d delta = right_m * right + up_m * up;
  pose_.p_W_m += delta;
  target_W_ += delta;
  unlock();
}

void CameraController::fly(double forward_m, double right_m, double up_m) {
  const Eigen::Vector3d delta = forward_m * pose_.optical_axis_W() +
                                right_m * (pose_.q_W_C * Eigen::Vector3d::UnitX()) +
                                up_m * Eigen::Vector3d::UnitZ();
  pose_.p_W_m += delta;
  target_W_ += delta;
  unlock();
}

void CameraController::look(double d_yaw_rad, double d_pitch_rad) {
  const double d = std::max(distance_m(), 1.0);
  const AzEl a = angles_of(pose_.optical_axis_W());
  const double e = std::clamp(a.elevation_rad + d_pitch_rad, -max_look_elevation_rad, max_look_elevation_rad);
  const Eigen::Vector3d dir = direction_from_angles(a.azimuth_rad + d_yaw_rad, e);
  pose_.q_W_C = look_rotation(dir);
  target_W_ = pose_.p_W_m + d * dir;
  unlock();
}

void CameraController::focus(const Eigen::Vector3d& target_W, double distance_m) {
  const AzEl a = angles_of(pose_.optical_axis_W());
  set_orbit(target_W, distance_m, a.azimuth_rad, std::min(a.elevation_rad, -20.0 * deg));
}

void CameraController::fit(const Eigen::AlignedBox3d& bounds_W, double aspect, double azimuth_grid_rad,
                           double elevation_rad) {
  if (bounds_W.isEmpty()) return;
  if (!(aspect > 0) || !std::isfinite(aspect)) throw std::invalid_argument("fit: aspect must be > 0");
  const Eigen::Vector3d centre = bounds_W.center();
  const Eigen::Vector3d dir =
      direction_from_angles(azimuth_grid_rad, std::clamp(elevation_rad, -max_orbit_elevation_rad, max_orbit_elevation_rad));
  const Eigen::Quaterniond q = look_rotation(dir);
  const double tan_h = std::tan(0.5 * hfov_deg_ * deg);
  const double tan_v = tan_h / aspect;
  // With the eye at centre - d·dir, a corner at c (camera axes, relative to the centre) is at
  // (c.x, c.y, c.z + d): inside the frustum when |c.x| <= tan_h·(c.z + d) and likewise for y. The
  // smallest such d over all corners, with a 5 % margin on the tangents, frames the box.
  double d = 1.0;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner = bounds_W.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i));
    const Eigen::Vector3d c = q.conjugate() * (corner - centre);
    d = std::max(d, std::abs(c.x()) / (0.95 * tan_h) - c.z());
    d = std::max(d, std::abs(c.y()) / (0.95 * tan_v) - c.z());
    d = std::max(d, near_m_ * 2.0 - c.z());
  }
  target_W_ = centre;
  pose_.p_W_m = centre - d * dir;
  pose_.q_W_C = q;
  // The far plane must reach beyond the farthest corner.
  far_m_ = std::max(far_m_, 4.0 * (d + bounds_W.diagonal().norm()));
  unlock();
}

void CameraController::jump_to(const world::camera::CameraPose& pose, const world::camera::CameraIntrinsics& intrinsics,
                               double orbit_distance_m) {
  pose_ = pose;
  target_W_ = pose.p_W_m + std::max(orbit_distance_m, 0.5) * pose.optical_axis_W();
  if (intrinsics.width_px > 0 && intrinsics.height_px > 0 && intrinsics.fx_px > 0 && intrinsics.fy_px > 0) {
    locked_intrinsics_ = intrinsics;
    hfov_deg_ = std::clamp(intrinsics.hfov_deg(), 5.0, 150.0);
  } else {
    unlock();
  }
}

void CameraController::set_pose(const world::camera::CameraPose& pose, std::optional<double> hfov_deg) {
  const double d = std::max(distance_m(), 1.0);
  pose_ = pose;
  target_W_ = pose.p_W_m + d * pose.optical_axis_W();
  if (hfov_deg) set_hfov_deg(*hfov_deg);
  unlock();
}

void CameraController::set_hfov_deg(double hfov_deg) {
  hfov_deg_ = std::clamp(hfov_deg, 5.0, 150.0);
  unlock();
}

void CameraController::set_clip(double near_m, double far_m) {
  if (!(near_m > 0) || !(far_m > near_m)) throw std::invalid_argument("clip planes: need 0 < near < far");
  near_m_ = near_m;
  far_m_ = far_m;
}

std::optional<CameraController::Rect> CameraController::photo_rect(int width_px, int height_px) const {
  if (!locked_intrinsics_ || width_px <= 0 || height_px <= 0) return std::nullopt;
  const world::camera::CameraIntrinsics& k = *locked_intrinsics_;
  const double s = std::min(static_cast<double>(width_px) / k.width_px, static_cast<double>(height_px) / k.height_px);
  const double x0 = 0.5 * (width_px - s * k.width_px);
  const double y0 = 0.5 * (height_px - s * k.height_px);
  return Rect{x0, y0, x0 + s * k.width_px, y0 + s * k.height_px};
}

app::render::ViewCamera CameraController::view_camera(int width_px, int height_px) const {
  if (width_px <= 0 || height_px <= 0) throw std::invalid_argument("view_camera: viewport size must be > 0");
  app::render::ViewCamera cam;
  cam.pose = pose_;
  cam.near_m = near_m_;
  cam.far_m = far_m_;
  if (const auto rect = photo_rect(width_px, height_px)) {
    // The photo scaled by s and placed at (x0, y0): a pixel u of the photo is at x0 + s·u, so
    // the principal point and the focal lengths scale the same way.
    const world::camera::CameraIntrinsics& k = *locked_intrinsics_;
    const double s = (rect->x1 - rect->x0) / k.width_px;
    cam.intrinsics.width_px = width_px;
    cam.intrinsics.height_px = height_px;
    cam.intrinsics.fx_px = s * k.fx_px;
    cam.intrinsics.fy_px = s * k.fy_px;
    cam.intrinsics.cx_px = rect->x0 + s * k.cx_px;
    cam.intrinsics.cy_px = rect->y0 + s * k.cy_px;
    return cam;
  }
  cam.intrinsics = world::camera::CameraIntrinsics::from_hfov(width_px, height_px, hfov_deg_);
  return cam;
}

} // namespace ave::app::viewer
