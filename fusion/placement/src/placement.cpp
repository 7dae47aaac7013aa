#include "fusion/placement/placement.hpp"

#include "ave/base/core/so3.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cmath>

namespace ave::fusion::placement {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite_box(const perception::detect::BoxPx& b) {
  return std::isfinite(b.x_px) && std::isfinite(b.y_px) && std::isfinite(b.w_px) && std::isfinite(b.h_px) &&
         b.w_px >= 0.0 && b.h_px > 0.0;
}

bool usable_covariance(const Eigen::Matrix<double, 6, 6>& c) {
  if (!c.allFinite()) return false;
  for (int i = 0; i < 6; ++i)
    if (c(i, i) < 0.0) return false;
  return true;
}

bool stands_on(world::raycast::SurfaceKind kind) {
  return kind == world::raycast::SurfaceKind::terrain || kind == world::raycast::SurfaceKind::ground_plane ||
         kind == world::raycast::SurfaceKind::building_roof;
}

// The ray of the foot pixel for a perturbation x = [δθ, δp_W, δu, δv] of the nominal pose and pixel.
struct FootRay {
  const PixelCamera& camera;
  const world::raycast::WorldRaycaster& world;
  Eigen::Matrix3d R_W_C;
  Eigen::Vector3d p_W_m;
  Eigen::Vector2d foot_px;
  RotationErrorSide side;

  std::optional<world::raycast::RayHit> cast(const Eigen::Matrix<double, 8, 1>& x) const {
    const auto ray = camera.ray_C(foot_px + x.segment<2>(6));
    if (!ray) return std::nullopt;
    const Eigen::Matrix3d dR = base::core::so3_exp_matrix(x.head<3>());
    const Eigen::Matrix3d R = side == RotationErrorSide::camera ? Eigen::Matrix3d(R_W_C * dR) : Eigen::Matrix3d(dR * R_W_C);
    return world.cast(p_W_m + x.segment<3>(3), R * *ray);
  }
};

// Projected image height (px) of an upright object of height_m standing at foot_W, or nullopt
// when either end does not project.
std::optional<double> projected_height_px(const PixelCamera& camera, const world::camera::CameraPose& pose,
                                          const Eigen::Vector3d& foot_W, double height_m) {
  const auto foot = camera.project_C(pose.to_camera(foot_W));
  const auto head = camera.project_C(pose.to_camera(foot_W + Eigen::Vector3d(0, 0, height_m)));
  if (!foot || !head) return std::nullopt;
  // A box's height is its vertical extent: compare like with like.
  return std::abs(foot->y() - head->y());
}

void range_check(Placement& out, const PixelCamera& camera, const world::camera::CameraPose& pose, const perception::detect::BoxPx& box,
                 const PlacementOptions& options) {
  if (!out.height_prior) return;
  const HeightPrior& prior = *out.height_prior;
  const double h_box = box.h_px;
  const bool ground_hit = out.hit && stands_on(out.hit->kind);
  if (ground_hit) {
    const auto lo = projected_height_px(camera, pose, out.hit->point_W_m, prior.min_m);
    const auto hi = projected_height_px(camera, pose, out.hit->point_W_m, prior.max_m);
    const auto nominal = projected_height_px(camera, pose, out.hit->point_W_m, prior.nominal_m);
    if (lo && hi && nominal && *nominal > 0.0) {
      out.implied_range_min_m = out.range_m * *lo / h_box;
      out.implied_range_max_m = out.range_m * *hi / h_box;
      out.implied_height_m = prior.nominal_m * h_box / *nominal;
    }
  }
  if (!std::isfinite(out.implied_range_min_m)) {
    // No usable hit: the pinhole relation at the image centre, range ≈ fy·H / h.
    out.implied_range_min_m = camera.fy_px() * prior.min_m / h_box;
    out.implied_range_max_m = camera.fy_px() * prior.max_m / h_box;
  }
  if (!ground_hit || out.foot_at_image_edge || !std::isfinite(out.implied_height_m)) return;
  const double tol = 1.0 + std::max(0.0, options.range_tolerance_fraction);
  const bool too_tall = out.range_m > out.implied_range_max_m * tol;  // box taller than H_max allows
  const bool too_small = out.range_m < out.implied_range_min_m / tol;
  if (out.top_at_image_edge) {
    // The object may reach above the image, so its true box is at least this tall: only "too
    // tall" can be told.
    if (too_tall) out.range_consistent = RangeConsistency::inconsistent;
    return;
  }
  out.range_consistent = too_tall || too_small ? RangeConsistency::inconsistent : RangeConsistency::consistent;
}

} // namespace

std::optional<Eigen::Vector3d> PinholePixelCamera::ray_C(const Eigen::Vector2d& pixel) const {
  if (!pixel.allFinite()) return std::nullopt;
  const Eigen::Vector3d r = intrinsics_.unproject(pixel);
  if (!r.allFinite()) return std::nullopt;
  return r;
}

std::optional<Eigen::Vector2d> PinholePixelCamera::project_C(const Eigen::Vector3d& p_C_m) const {
  return intrinsics_.project(p_C_m);
}

std::optional<Eigen::Vector3d> TsaiPixelCamera::ray_C(const Eigen::Vector2d& pixel) const {
  if (!camera_.pixel_in_valid_region(pixel)) return std::nullopt;
  return camera_.ray_direction_C(pixel);
}

std::map<std::string, HeightPrior, std::less<>> default_height_priors() {
  return {
      {"person", {1.7, 1.5, 2.0}},
      {"car", {1.5, 1.4, 1.9, 1.1, 0.8}},
      {"truck", {3.0, 2.0, 4.5, 2.0, 1.5}},
      {"bus", {3.2, 2.7, 4.2, 2.5, 1.5}},
  };
}

std::string_view to_string(PlacementStatus status) {
  switch (status) {
  case PlacementStatus::placed: return "placed";
  case PlacementStatus::no_hit: return "no_hit";
  case PlacementStatus::wall_hit: return "wall_hit";
  case PlacementStatus::out_of_range: return "out_of_range";
  case PlacementStatus::invalid_input: return "invalid_input";
  }
  return "unknown";
}

std::string_view to_string(RangeConsistency c) {
  switch (c) {
  case RangeConsistency::unknown: return "unknown";
  case RangeConsistency::consistent: return "consistent";
  case RangeConsistency::inconsistent: return "inconsistent";
  }
  return "unknown";
}

Placement place(const PixelCamera& camera, const Eigen::Matrix<double, 6, 6>& pose_covariance,
                const perception::detect::BoxPx& box, std::string_view label, const world::raycast::WorldRaycaster& world,
                const PlacementOptions& options) {
  Placement out;
  if (!finite_box(box) || !usable_covariance(pose_covariance)) return out;
  out.foot_px = Eigen::Vector2d(box.foot_x_px(), box.foot_y_px());
  out.foot_sigma_px = std::max(0.0, options.foot_sigma_fraction_of_height * box.h_px + options.foot_sigma_floor_px);
  out.foot_at_image_edge = box.bottom_px() >= camera.height_px() - options.image_edge_margin_px;
  out.top_at_image_edge = box.y_px <= options.image_edge_margin_px;
  if (const auto it = options.height_priors.find(label); it != options.height_priors.end()) out.height_prior = it->second;

  const world::camera::CameraPose pose = camera.pose_W_C();
  const FootRay foot{camera, world, pose.q_W_C.normalized().toRotationMatrix(), pose.p_W_m, out.foot_px,
                     options.rotation_error_side};
  if (!camera.ray_C(out.foot_px)) return out;  // invalid_input
  const Eigen::Matrix<double, 8, 1> zero = Eigen::Matrix<double, 8, 1>::Zero();
  out.hit = foot.cast(zero);
  if (!out.hit) {
    out.status = PlacementStatus::no_hit;
    range_check(out, camera, pose, box, options);
    return out;
  }
  out.range_m = out.hit->distance_m;
  if (!(out.range_m <= options.max_range_m)) {
    out.status = PlacementStatus::out_of_range;
    range_check(out, camera, pose, box, options);
    return out;
  }
  if (!stands_on(out.hit->kind)) {
    out.status = PlacementStatus::wall_hit;
    range_check(out, camera, pose, box, options);
    return out;
  }
  out.status = PlacementStatus::placed;
  out.p_W_m = out.hit->point_W_m;

  // Covariance of the inputs x = [δθ, δp_W, δu, δv].
  Eigen::Matrix<double, 8, 8> input_cov = Eigen::Matrix<double, 8, 8>::Zero();
  input_cov.topLeftCorner<6, 6>() = 0.5 * (pose_covariance + pose_covariance.transpose());
  input_cov(6, 6) = input_cov(7, 7) = out.foot_sigma_px * out.foot_sigma_px;
  const std::array<double, 8> steps = {
      options.jacobian_rotation_step_rad,    options.jacobian_rotation_step_rad,    options.jacobian_rotation_step_rad,
      options.jacobian_translation_step_m,   options.jacobian_translation_step_m,   options.jacobian_translation_step_m,
      options.jacobian_pixel_step_px,        options.jacobian_pixel_step_px};
  Eigen::Matrix<double, 3, 8> J = Eigen::Matrix<double, 3, 8>::Zero();
  out.covariance_valid = true;
  std::array<bool, 8> column_failed{};
  for (int i = 0; i < 8; ++i) {
    if (input_cov.row(i).cwiseAbs().maxCoeff() == 0.0) continue;  // no uncertainty: no casts
    const double h = steps[static_cast<std::size_t>(i)];
    Eigen::Matrix<double, 8, 1> dx = zero;
    dx(i) = h;
    const auto plus = foot.cast(dx);
    const auto minus = foot.cast(-dx);
    if (plus && minus) {
      J.col(i) = (plus->point_W_m - minus->point_W_m) / (2.0 * h);
    } else if (plus) {
      J.col(i) = (plus->point_W_m - out.hit->point_W_m) / h;
    } else if (minus) {
      J.col(i) = (out.hit->point_W_m - minus->point_W_m) / h;
    } else {
      column_failed[static_cast<std::size_t>(i)] = true;
      out.covariance_valid = false;
    }
  }
  Eigen::Matrix3d cov = J * input_cov * J.transpose();
  cov = 0.5 * (cov + cov.transpose());
  for (std::size_t i = 0; i < 8; ++i)
    if (column_failed[i]) cov.diagonal().setConstant(kInf);
  out.covariance_m2 = cov;
  range_check(out, camera, pose, box, options);
  out.ground_contact_W_m = out.p_W_m;
  if (out.height_prior && out.height_prior->centre_depth_m > 0) {
    const Eigen::Vector2d away = (*out.p_W_m - pose.p_W_m).head<2>();
    if (away.norm() > 1e-9) out.p_W_m->head<2>() += out.height_prior->centre_depth_m * away.normalized();
    const double extent2 = out.height_prior->extent_sigma_m * out.height_prior->extent_sigma_m;
    out.covariance_m2(0, 0) += extent2;
    out.covariance_m2(1, 1) += extent2;
  }
  return out;
}

Placement place(const world::camera::CameraIntrinsics& intrinsics, const world::camera::CameraPose& pose_W_C,
                const Eigen::Matrix<double, 6, 6>& pose_covariance, const perception::detect::BoxPx& box, std::string_view label,
                const world::raycast::WorldRaycaster& world, const PlacementOptions& options) {
  return place(PinholePixelCamera(intrinsics, pose_W_C), pose_covariance, box, label, world, options);
}

Placement place(const world::camera::TsaiCamera& camera, const Eigen::Matrix<double, 6, 6>& pose_covariance,
                const perception::detect::BoxPx& box, std::string_view label, const world::raycast::WorldRaycaster& world,
                const PlacementOptions& options) {
  return place(TsaiPixelCamera(camera), pose_covariance, box, label, world, options);
}

} // namespace ave::fusion::placement
