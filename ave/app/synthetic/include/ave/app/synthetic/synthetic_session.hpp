#pragma once
// A simulated phone session written to the store: the fusion simulator's IMU, magnetometer and
// GNSS stream through the real PoseEstimator, and every n-th frame becomes a photo rendered by the
// synthetic camera (procedural facades) from the frame's TRUE pose, stored with the estimator's
// pose (source 'ekf') and the truth in the frame's meta. The demo uses it when no real session is
// at hand; tests use it as a session whose right answers are known.
#include "fusion/sim/trajectory.hpp"
#include "ave/world/camera/camera_model.hpp"
#include "ave/world/model/world_model.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ave::app::render {
class SceneRenderer;
}
namespace ave::ingest::store {
class Store;
}

namespace ave::app::synthetic {

struct SyntheticSessionOptions {
  fusion::sim::Scenario scenario = fusion::sim::Scenario::pan;  // pan: standing in a street, looking around
  double duration_s = 45.0;     // (0, 3600]
  std::uint64_t seed = 1;
  double photo_interval_s = 3.0;  // one stored photo per interval after the first convergence_s, > 0
  double convergence_s = 15.0;    // no photos before the filters have settled, >= 0
  int photo_width_px = 720;       // portrait phone image, > 0
  int photo_height_px = 960;
  double photo_hfov_deg = 55.0;   // of the image's width, (0, 179]
  // Where the walker stands (W, metres, ground z is looked up); nullopt: the open ground point
  // nearest the world's centre, at least 4 m from any building's bounding box.
  std::optional<Eigen::Vector2d> start_xy_W_m;
  std::string label = "synthetic phone session";
  std::string world_name = "world";
  std::int64_t start_utc_ns = 1'780'000'000'000'000'000;  // 2026-05-28, within WMM2025
};

struct SyntheticSessionResult {
  std::int64_t session_id = 0;
  std::int64_t world_id = 0;
  std::size_t photos = 0;
  Eigen::Vector3d start_W_m = Eigen::Vector3d::Zero();
  double rms_position_error_m = 0;   // estimator vs truth over the stored photos
  double rms_rotation_error_deg = 0;
};

// Where a simulated walker stands: the open ground point nearest the world's centre, at least 4 m
// from any building's bounding box, with z on the ground as `facades` draws it (metres, W).
// Throws ave::base::core::InputError when the world has no such point. The GL context must be current.
Eigen::Vector3d synthetic_standing_point(const world::model::WorldModel& world, app::render::SceneRenderer& facades);

// The synthetic camera's photo from `pose`: the world with procedural facades and lighting, no
// projectors, as a JPEG of `jpeg_quality` (1..100). The GL context must be current.
std::vector<std::uint8_t> render_synthetic_photo_jpeg(app::render::SceneRenderer& facades, const world::camera::CameraPose& pose,
                                                      const world::camera::CameraIntrinsics& intrinsics, int jpeg_quality);

// `facades` must draw `world` (it renders the photos with SurfaceStyle::procedural_facades and
// lighting); its GL context must be current. Throws std::invalid_argument for bad options,
// ave::base::core::InputError when the world has no open ground to stand on, ave::base::core::OutputError when the store
// cannot be written (a photo is one transaction: frame, pose, so nothing half-written remains).
SyntheticSessionResult write_synthetic_session(ingest::store::Store& store, const world::model::WorldModel& world,
                                               app::render::SceneRenderer& facades, const SyntheticSessionOptions& options);

} // namespace ave::app::synthetic
