#pragma once
// GL-free camera geometry of the renderer: the projection of camera frame C (x right, y down,
// z forward) straight into OpenGL clip space, and the frustum of an image in undistorted
// normalised coordinates. Kept apart from the GL code so it can be tested and reused without a
// context.
#include "ave/world/camera/camera_model.hpp"

#include <Eigen/Core>

#include <array>

namespace ave::app::render::detail {

// A rectangle of normalised undistorted coordinates (x_u = X/Z, y_u = Y/Z in C).
struct TangentExtents {
  double x_min = -1, x_max = 1, y_min = -1, y_max = 1;
};

// The pinhole image rectangle of `intrinsics`, distortion ignored (the view camera).
TangentExtents pinhole_extents(const world::camera::CameraIntrinsics& intrinsics);
// A rectangle that holds every pixel of the image once the distortion is inverted (the image
// border is sampled and unprojected), grown by `margin` (fraction of its size) on each side.
TangentExtents undistorted_extents(const world::camera::CameraIntrinsics& intrinsics, double margin = 0.01);

// Clip coordinates from camera coordinates C: x_u in [x_min, x_max] -> NDC x in [-1, 1],
// y_u in [y_min, y_max] -> NDC y in [+1, -1] (the image's top row at the top of the GL
// framebuffer), Z in [near, far] -> NDC z in [-1, 1]; clip w = Z.
Eigen::Matrix4d clip_from_camera(const TangentExtents& extents, double near_m, double far_m);
// The rigid transform C <- W (4x4) of a pose T_W_C.
Eigen::Matrix4d camera_from_world(const world::camera::CameraPose& pose);

// The 6 planes (a, b, c, d; inside where a x + b y + c z + d >= 0) of the frustum of
// clip_from_world (Gribb & Hartmann).
std::array<Eigen::Vector4d, 6> frustum_planes(const Eigen::Matrix4d& clip_from_world);

// q_W_C of a camera whose optical axis has azimuth `azimuth_grid_rad` (clockwise from grid north)
// and elevation `elevation_rad`, with no roll (image x axis horizontal).
Eigen::Quaterniond look_rotation(double azimuth_grid_rad, double elevation_rad);

} // namespace ave::app::render::detail
