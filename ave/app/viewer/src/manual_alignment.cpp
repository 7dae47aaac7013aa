// Manual alignment; see manual_alignment.hpp.
#include "ave/app/viewer/manual_alignment.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/world_frame.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace ave::app::viewer {
namespace {

double convergence_at(const world::model::WorldModel& world, const Eigen::Vector3d& p_W) {
  // The world frame of this world, in its own zone: the camera may be outside the anchor's
  // standard zone and must still use the world's.
  const base::geo::WorldFrame frame(base::geo::Geodetic{world.anchor.lat_deg, world.anchor.lon_deg},
                              base::geo::UtmZone{world.anchor.utm_zone, world.anchor.northern_hemisphere});
  return frame.grid_convergence_rad(frame.to_geodetic(p_W.head<2>()));
}

} // namespace

ManualAlignment::ManualAlignment(const world::model::WorldModel& world, const app::scene::PosedFrame& frame)
    : original_(frame), grid_convergence_rad_(convergence_at(world, frame.pose.p_W_m)) {
  initial_.angles = world::camera::people_angles_from_rotation(frame.pose.q_W_C, grid_convergence_rad_);
  initial_.hfov_deg = frame.intrinsics.fx_px > 0 ? frame.intrinsics.hfov_deg() : 60.0;
  edit_ = initial_;
}

bool ManualAlignment::changed() const {
  const auto& a = edit_;
  const auto& b = initial_;
  return a.east_m != b.east_m || a.north_m != b.north_m || a.up_m != b.up_m || a.angles.yaw_deg != b.angles.yaw_deg ||
         a.angles.pitch_deg != b.angles.pitch_deg || a.angles.roll_deg != b.angles.roll_deg || a.hfov_deg != b.hfov_deg;
}

world::camera::CameraPose ManualAlignment::pose() const {
  if (!changed()) return original_.pose;  // bit for bit: no round trip through the angles
  world::camera::CameraPose p;
  p.p_W_m = original_.pose.p_W_m + Eigen::Vector3d(edit_.east_m, edit_.north_m, edit_.up_m);
  p.q_W_C = world::camera::rotation_from_people_angles(edit_.angles, grid_convergence_rad_).normalized();
  return p;
}

world::camera::CameraIntrinsics ManualAlignment::intrinsics() const {
  if (!(edit_.hfov_deg > 1 && edit_.hfov_deg < 179)) throw std::invalid_argument("field of view must be in (1, 179) degrees");
  world::camera::CameraIntrinsics k = original_.intrinsics;
  if (edit_.hfov_deg == initial_.hfov_deg) return k;
  // fx from the horizontal field of view of the (undistorted) image; fy keeps the pixel aspect.
  const double fx = 0.5 * k.width_px / std::tan(0.5 * edit_.hfov_deg * std::numbers::pi / 180.0);
  const double ratio = k.fx_px > 0 ? k.fy_px / k.fx_px : 1.0;
  k.fx_px = fx;
  k.fy_px = fx * ratio;
  return k;
}

app::scene::PosedFrame ManualAlignment::edited_frame() const {
  app::scene::PosedFrame f = original_;
  f.pose = pose();
  f.intrinsics = intrinsics();
  f.pose_kind = app::scene::PoseKind::manual;
  f.pose_partial = false;
  f.covariance.reset();
  return f;
}

std::int64_t save_manual_alignment(const std::filesystem::path& database, const world::model::WorldModel& world,
                                   const std::string& world_name, std::int64_t frame_id,
                                   const world::camera::CameraPose& pose,
                                   const std::optional<world::camera::CameraIntrinsics>& intrinsics) {
  ingest::store::OpenOptions options;
  options.mode = ingest::store::OpenMode::read_write;
  ingest::store::Store db = ingest::store::Store::open(database, options);
  if (!db.frame(frame_id)) throw base::core::InputError(database.string(), "frame " + std::to_string(frame_id) + " does not exist");
  const std::int64_t world_id = ingest::store::ensure_world_record(db, world.anchor, world_name);
  return app::scene::save_manual_pose(db, world_id, frame_id, pose, intrinsics);
}

} // namespace ave::app::viewer
