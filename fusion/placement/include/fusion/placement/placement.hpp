#pragma once
// Placement in 3D: where a detected person or vehicle stands in the world, with its uncertainty.
//
// The ground contact of a box is its bottom centre (BoxPx::foot_*). Its ray, from the camera
// centre through that pixel, is cast through the world (WorldRaycaster: terrain and building
// meshes, or a ground plane). The covariance of the hit point comes from the camera pose's
// covariance and from the pixel noise of the foot point, propagated by numerical (central
// difference) Jacobians through the ray cast itself, so terrain slope and grazing angles are in it.
//
// A cross-check on the range uses the box height: an object of known height (a person is
// 1.5–2.0 m) seen h pixels tall at the hit must be at a range the box height implies.
//
// Frames and units follow CONVENTIONS.md: W is x east, y grid north, z up, metres; C is x right,
// y down, z forward; pixels have their origin at the top-left corner of the image.
#include "ave/perception/detect/detection.hpp"
#include "ave/world/camera/camera_model.hpp"
#include "ave/world/raycast/raycaster.hpp"
#include "ave/world/camera/tsai_camera.hpp"

#include <Eigen/Core>

#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>

namespace ave::fusion::placement {

// A camera as placement sees it: pixels ↔ rays in C, and the pose T_W_C.
class PixelCamera {
public:
  virtual ~PixelCamera() = default;
  virtual int width_px() const = 0;
  virtual int height_px() const = 0;
  // Unit ray in C through a pixel; nullopt where the model has none (outside its valid region).
  virtual std::optional<Eigen::Vector3d> ray_C(const Eigen::Vector2d& pixel) const = 0;
  // Camera coordinates (m) to pixel; nullopt behind the camera or outside the valid region.
  virtual std::optional<Eigen::Vector2d> project_C(const Eigen::Vector3d& p_C_m) const = 0;
  virtual world::camera::CameraPose pose_W_C() const = 0;
  // Vertical focal length in pixels (a fallback for sizes when a projection is not possible).
  virtual double fy_px() const = 0;
};

// Pinhole with radial distortion (CameraIntrinsics) at a pose.
class PinholePixelCamera final : public PixelCamera {
public:
  PinholePixelCamera(const world::camera::CameraIntrinsics& intrinsics, const world::camera::CameraPose& pose)
      : intrinsics_(intrinsics), pose_(pose) {}
  int width_px() const override { return intrinsics_.width_px; }
  int height_px() const override { return intrinsics_.height_px; }
  std::optional<Eigen::Vector3d> ray_C(const Eigen::Vector2d& pixel) const override;
  std::optional<Eigen::Vector2d> project_C(const Eigen::Vector3d& p_C_m) const override;
  world::camera::CameraPose pose_W_C() const override { return pose_; }
  double fy_px() const override { return intrinsics_.fy_px; }

private:
  world::camera::CameraIntrinsics intrinsics_;
  world::camera::CameraPose pose_;
};

// A Tsai calibration (PETS 2009): its pose is its own extrinsic.
class TsaiPixelCamera final : public PixelCamera {
public:
  explicit TsaiPixelCamera(world::camera::TsaiCamera camera) : camera_(std::move(camera)), pose_(camera_.pose_W_C()) {}
  int width_px() const override { return camera_.width_px(); }
  int height_px() const override { return camera_.height_px(); }
  std::optional<Eigen::Vector3d> ray_C(const Eigen::Vector2d& pixel) const override;
  std::optional<Eigen::Vector2d> project_C(const Eigen::Vector3d& p_C_m) const override { return camera_.project_C(p_C_m); }
  world::camera::CameraPose pose_W_C() const override { return pose_; }
  double fy_px() const override { return camera_.fy_px(); }

private:
  world::camera::TsaiCamera camera_;
  world::camera::CameraPose pose_;
};

// Which side of T_W_C the rotation error of the 6×6 pose covariance lives on. The covariance is
// on ξ = [δθ (rad), δp_W (m)], rotation first, and the true camera centre is p̂_W + δp_W.
//   camera: R_W_C = R̂_W_C · Exp(δθ_C), the error in camera axes. This is what AVE's fusion
//           writes (FramePose, docs/SENSOR_AXES.md, docs/PUBLISH.md) and the store keeps.
//   world:  R_W_C = Exp(δθ_W) · R̂_W_C, the error in world axes (the orientation filter's own).
// Σ_camera = R̂ᵀ Σ_world R̂ for the same uncertainty.
enum class RotationErrorSide { camera, world };

// Height of an upright object class, metres: nominal and the plausible range.
struct HeightPrior {
  double nominal_m = 0.0;
  double min_m = 0.0;
  double max_m = 0.0;
  // The bottom centre of a vehicle's box is its nearest ground edge, not the middle of its
  // footprint: the placed position is moved this far further from the camera (horizontally),
  // and extent_sigma_m is added to its horizontal standard deviation (in quadrature). 0 for
  // people, whose feet are their ground position.
  double centre_depth_m = 0.0;
  double extent_sigma_m = 0.0;
};

// Person 1.7 (1.5–2.0); car 1.5 (1.4–1.9), centre 1.1 m behind its nearest edge (± 0.8 m);
// truck 3.0 (2.0–4.5), 2.0 m (± 1.5); bus 3.2 (2.7–4.2), 2.5 m (± 1.5). Keys are
// COCO class names, matched exactly.
std::map<std::string, HeightPrior, std::less<>> default_height_priors();

struct PlacementOptions {
  // Pixel noise of the foot point, standard deviation in both u and v:
  // sigma_px = foot_sigma_fraction_of_height · box height + foot_sigma_floor_px.
  double foot_sigma_fraction_of_height = 0.05;
  double foot_sigma_floor_px = 1.0;
  // Hits farther than this from the camera centre are out_of_range, metres.
  double max_range_m = 500.0;
  RotationErrorSide rotation_error_side = RotationErrorSide::camera;
  // Central-difference steps of the numerical Jacobian (small against any sane sigma, large
  // against rounding at ranges of a few hundred metres).
  double jacobian_rotation_step_rad = 1e-5;
  double jacobian_translation_step_m = 1e-3;
  double jacobian_pixel_step_px = 0.05;
  // Range cross-check: consistent when the cast range lies in the implied interval widened by
  // this fraction on both sides, i.e. [lo / (1 + tol), hi · (1 + tol)].
  double range_tolerance_fraction = 0.2;
  // A box whose top or bottom lies within this many pixels of the image edge may be cut off
  // (Placement::foot_at_image_edge, top_at_image_edge).
  double image_edge_margin_px = 1.0;
  std::map<std::string, HeightPrior, std::less<>> height_priors = default_height_priors();
};

enum class PlacementStatus {
  placed,        // on terrain, the ground plane or a roof: p_W_m and covariance_m2 are set
  no_hit,        // the foot ray meets nothing (sky, beyond the world's edge)
  wall_hit,      // the foot ray meets a building wall or a floor's underside: no position guess
  out_of_range,  // the hit is farther than max_range_m
  invalid_input, // empty/non-finite box, non-finite or negative-variance pose covariance, or a
                 // foot pixel outside the camera model's valid region
};
std::string_view to_string(PlacementStatus status);

enum class RangeConsistency { unknown, consistent, inconsistent };
std::string_view to_string(RangeConsistency consistency);

struct Placement {
  PlacementStatus status = PlacementStatus::invalid_input;
  std::optional<Eigen::Vector3d> p_W_m;  // placed only: the object's ground position (see HeightPrior)
  std::optional<Eigen::Vector3d> ground_contact_W_m;  // placed only: where the foot ray met the surface
  // Covariance of p_W_m, m², placed only (NaN otherwise). On a plane it is singular along the
  // normal. covariance_valid is false when a Jacobian column could not be formed (the perturbed
  // rays miss on both sides); such columns leave +inf on the diagonal.
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  bool covariance_valid = false;
  std::optional<world::raycast::RayHit> hit;  // the nominal foot ray's hit, whatever its kind
  double range_m = std::numeric_limits<double>::quiet_NaN();  // camera centre to the hit
  Eigen::Vector2d foot_px = Eigen::Vector2d::Zero();
  double foot_sigma_px = 0.0;
  // The box's bottom at (or beyond) the image's bottom edge: the object may be cut off, its foot
  // point is then not its ground contact, and the range check is unknown.
  bool foot_at_image_edge = false;
  // The box's top at (or above) the image's top edge: the object may be taller than its box, so
  // the range check can only say "inconsistent" (box too tall), else unknown.
  bool top_at_image_edge = false;

  // Range cross-check (for labels with a HeightPrior).
  RangeConsistency range_consistent = RangeConsistency::unknown;
  std::optional<HeightPrior> height_prior;
  // The range interval the box height implies for the prior's min and max heights, metres. At a
  // hit: r · h_pred(H) / h_box, with h_pred(H) the projected height of an upright H at the hit
  // (perspective, tilt and distortion included). Without a hit: fy · H / h_box.
  double implied_range_min_m = std::numeric_limits<double>::quiet_NaN();
  double implied_range_max_m = std::numeric_limits<double>::quiet_NaN();
  // The object height the box implies at the hit, metres (NaN without a hit).
  double implied_height_m = std::numeric_limits<double>::quiet_NaN();
};

// Places the ground contact of `box` (pixels of the camera's image). `pose_covariance` is the
// 6×6 covariance of the camera pose on [δθ (rad), δp_W (m)] with the rotation error on
// options.rotation_error_side (default camera, as the store keeps it); zero for a calibrated
// camera. `label` picks the height prior ("person", "car", ...; others: range check unknown).
// Never throws for bad input: it is reported as invalid_input.
Placement place(const PixelCamera& camera, const Eigen::Matrix<double, 6, 6>& pose_covariance,
                const perception::detect::BoxPx& box, std::string_view label, const world::raycast::WorldRaycaster& world,
                const PlacementOptions& options = {});

Placement place(const world::camera::CameraIntrinsics& intrinsics, const world::camera::CameraPose& pose_W_C,
                const Eigen::Matrix<double, 6, 6>& pose_covariance, const perception::detect::BoxPx& box, std::string_view label,
                const world::raycast::WorldRaycaster& world, const PlacementOptions& options = {});

Placement place(const world::camera::TsaiCamera& camera, const Eigen::Matrix<double, 6, 6>& pose_covariance,
                const perception::detect::BoxPx& box, std::string_view label, const world::raycast::WorldRaycaster& world,
                const PlacementOptions& options = {});

inline Placement place(const PixelCamera& camera, const Eigen::Matrix<double, 6, 6>& pose_covariance,
                       const perception::detect::Detection& detection, const world::raycast::WorldRaycaster& world,
                       const PlacementOptions& options = {}) {
  return place(camera, pose_covariance, detection.box, detection.label, world, options);
}

} // namespace ave::fusion::placement
