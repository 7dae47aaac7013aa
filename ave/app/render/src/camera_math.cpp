// Camera geometry for the renderer (see camera_math.hpp) and fit_view.
#include "camera_math.hpp"

#include "ave/app/render/scene_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace ave::app::render {
namespace detail {

TangentExtents pinhole_extents(const world::camera::CameraIntrinsics& k) {
  return {-k.cx_px / k.fx_px, (k.width_px - k.cx_px) / k.fx_px, -k.cy_px / k.fy_px, (k.height_px - k.cy_px) / k.fy_px};
}

TangentExtents undistorted_extents(const world::camera::CameraIntrinsics& k, double margin) {
  if (!k.has_distortion()) {
    TangentExtents e = pinhole_extents(k);
    const double mx = (e.x_max - e.x_min) * margin, my = (e.y_max - e.y_min) * margin;
    return {e.x_min - mx, e.x_max + mx, e.y_min - my, e.y_max + my};
  }
  // With barrel or pincushion distortion the undistorted image of the border is curved: the
  // extreme coordinates can lie anywhere along an edge, so the whole border is sampled.
  TangentExtents e{1e300, -1e300, 1e300, -1e300};
  const int n = 64;
  auto add = [&](double px, double py) {
    const Eigen::Vector3d ray = k.unproject(Eigen::Vector2d(px, py));
    if (ray.z() <= 1e-9) return;
    const double x = ray.x() / ray.z(), y = ray.y() / ray.z();
    e.x_min = std::min(e.x_min, x), e.x_max = std::max(e.x_max, x);
    e.y_min = std::min(e.y_min, y), e.y_max = std::max(e.y_max, y);
  };
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    add(t * k.width_px, 0), add(t * k.width_px, k.height_px);
    add(0, t * k.height_px), add(k.width_px, t * k.height_px);
  }
  const double mx = (e.x_max - e.x_min) * margin, my = (e.y_max - e.y_min) * margin;
  return {e.x_min - mx, e.x_max + mx, e.y_min - my, e.y_max + my};
}

Eigen::Matrix4d clip_from_camera(const TangentExtents& e, double n, double f) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  const double sx = 2.0 / (e.x_max - e.x_min), sy = 2.0 / (e.y_max - e.y_min);
  m(0, 0) = sx;
  m(0, 2) = -(e.x_max + e.x_min) / (e.x_max - e.x_min);
  m(1, 1) = -sy;
  m(1, 2) = (e.y_max + e.y_min) / (e.y_max - e.y_min);
  m(2, 2) = (f + n) / (f - n);
  m(2, 3) = -2.0 * f * n / (f - n);
  m(3, 2) = 1.0;
  return m;
}

Eigen::Matrix4d camera_from_world(const world::camera::CameraPose& pose) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d r_c_w = pose.q_W_C.normalized().toRotationMatrix().transpose();
  m.topLeftCorner<3, 3>() = r_c_w;
  m.topRightCorner<3, 1>() = -r_c_w * pose.p_W_m;
  return m;
}

std::array<Eigen::Vector4d, 6> frustum_planes(const Eigen::Matrix4d& m) {
  const Eigen::Vector4d r0 = m.row(0).transpose(), r1 = m.row(1).transpose(), r2 = m.row(2).transpose(),
                        r3 = m.row(3).transpose();
  return {r3 + r0, r3 - r0, r3 + r1, r3 - r1, r3 + r2, r3 - r2};
}

Eigen::Quaterniond look_rotation(double azimuth, double elevation) {
  const Eigen::Vector3d forward(std::sin(azimuth) * std::cos(elevation), std::cos(azimuth) * std::cos(elevation),
                                std::sin(elevation));
  // Right is horizontal: forward x up, which is degenerate only when looking straight up or down;
  // there the image x axis is taken along the azimuth's east-pointing perpendicular.
  Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
  if (right.norm() < 1e-9) right = Eigen::Vector3d(std::cos(azimuth), -std::sin(azimuth), 0.0);
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right).normalized();
  Eigen::Matrix3d r;
  r.col(0) = right;
  r.col(1) = down;
  r.col(2) = forward;
  return Eigen::Quaterniond(r).normalized();
}

} // namespace detail

ViewCamera fit_view(const Eigen::AlignedBox3d& bounds_W, int width_px, int height_px, double hfov_deg,
                    double pitch_deg, double yaw_grid_deg) {
  if (bounds_W.isEmpty()) throw std::invalid_argument("fit_view: empty bounds");
  ViewCamera camera;
  camera.intrinsics = world::camera::CameraIntrinsics::from_hfov(width_px, height_px, hfov_deg);
  const double half_fov =
      0.5 * std::min(camera.intrinsics.hfov_deg(), camera.intrinsics.vfov_deg()) * std::numbers::pi / 180.0;
  const Eigen::Vector3d centre = bounds_W.center();
  const double radius = std::max(0.5 * bounds_W.diagonal().norm(), 1.0);
  // The bounding sphere just fits inside the narrower field of view.
  const double distance = radius / std::sin(half_fov);
  const double az = yaw_grid_deg * std::numbers::pi / 180.0, el = pitch_deg * std::numbers::pi / 180.0;
  camera.pose.q_W_C = detail::look_rotation(az, el);
  camera.pose.p_W_m = centre - distance * camera.pose.optical_axis_W();
  camera.near_m = std::max(0.1, 0.5 * (distance - radius));
  camera.far_m = distance + 2.0 * radius + 10.0;
  return camera;
}

} // namespace ave::app::render
