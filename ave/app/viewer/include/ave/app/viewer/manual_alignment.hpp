#pragma once
// Manual alignment of one frame: the operator nudges the camera's position (east/north/up
// offsets in W), its yaw/pitch/roll (people's convention, degrees, yaw from TRUE north) and its
// horizontal field of view, sees the projection follow, and saves the result as a 'manual' pose.
// GL-free.
#include "ave/app/scene/posed_frame.hpp"
#include "ave/world/camera/camera_model.hpp"
#include "ave/world/model/world_model.hpp"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace ave::app::viewer {

// What the operator edits, relative to the frame's pose when editing began.
struct AlignmentEdit {
  double east_m = 0, north_m = 0, up_m = 0;  // offset of the camera centre in W (grid axes)
  world::camera::PeopleAngles angles;                // absolute yaw/pitch/roll, degrees
  double hfov_deg = 60;                      // absolute horizontal field of view, (1, 179)
};

// Edits one frame. The meridian convergence at the camera (from the world's anchor and zone)
// turns people's true-north yaw into W's grid.
class ManualAlignment {
public:
  ManualAlignment(const world::model::WorldModel& world, const app::scene::PosedFrame& frame);

  const app::scene::PosedFrame& original() const { return original_; }
  // The edit that reproduces the original pose (zero offsets, its angles and field of view).
  const AlignmentEdit& initial() const { return initial_; }
  AlignmentEdit& edit() { return edit_; }
  const AlignmentEdit& edit() const { return edit_; }
  void reset() { edit_ = initial_; }
  bool changed() const;

  // The edited pose and intrinsics (the field of view changes the focal lengths, keeping the
  // image size, principal point, aspect of the pixels and distortion). Throws
  // std::invalid_argument when hfov is outside (1, 179) degrees.
  world::camera::CameraPose pose() const;
  world::camera::CameraIntrinsics intrinsics() const;
  // The original frame with the edited pose and intrinsics, kind 'manual', no longer partial.
  app::scene::PosedFrame edited_frame() const;

private:
  app::scene::PosedFrame original_;
  double grid_convergence_rad_ = 0;
  AlignmentEdit initial_, edit_;
};

// Saves `pose` (with the edited `intrinsics`, when given) as a manual pose of `frame_id` in the store at `database` (opened read-write),
// in the world record named `world_name` (added when absent, scene::ensure_world_record). Returns
// the new pose's id. Throws ave::base::core::InputError naming the database when it cannot be opened for
// writing or the frame does not exist; ave::base::core::OutputError when the write fails.
std::int64_t save_manual_alignment(const std::filesystem::path& database, const world::model::WorldModel& world,
                                   const std::string& world_name, std::int64_t frame_id,
                                   const world::camera::CameraPose& pose,
                                   const std::optional<world::camera::CameraIntrinsics>& intrinsics = std::nullopt);

} // namespace ave::app::viewer
