#pragma once
// Frames of an AVE store, posed in one world: the viewer's and `ave render`'s store source, and
// the write-back of manual poses.
#include "ave/app/scene/posed_frame.hpp"
#include "ave/world/model/world_model.hpp"

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ave::ingest::store {
class Store;
}

namespace ave::app::scene {

// The best pose of one frame in `world`: manual > ekf > exif `poses` rows of that world, else one
// derived from the frame's EXIF geo pose (position through the world frame, heading from the
// compass when present, pitch/roll from EXIF when present, else 0 and pose_partial = true).
// nullopt when the frame has no pose and no geo pose, or no intrinsics. Throws ave::base::core::InputError
// naming the database when frame_id does not exist.
std::optional<PosedFrame> load_posed_frame(const ingest::store::Store& store, const world::model::WorldModel& world,
                                           std::int64_t frame_id);

// Saves `pose` as a manual pose of `frame_id` (source 'manual', created now); returns its id.
// `intrinsics`, when given (an alignment that adjusted the field of view), are stored with the
// pose and load_posed_frame returns them with it; their image size must be the frame's.
// Throws std::invalid_argument for intrinsics of another size or non-positive focal lengths.
std::int64_t save_manual_pose(ingest::store::Store& store, std::int64_t world_id, std::int64_t frame_id,
                              const world::camera::CameraPose& pose,
                              const std::optional<world::camera::CameraIntrinsics>& intrinsics = std::nullopt);

// Every posed frame of the store (all sessions), in time order, once; later polls return frames
// whose pose rows were added since (e.g. a manual pose saved by another process).
class StoreFrameSource final : public FrameSource {
public:
  // Opens the database read-only. Throws ave::base::core::InputError naming it.
  StoreFrameSource(const std::filesystem::path& database, const world::model::WorldModel& world);
  ~StoreFrameSource() override;
  std::vector<PosedFrame> poll() override;
  std::string describe() const override;
  std::size_t frames_without_pose() const;  // skipped so far (no pose and no GPS)

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::app::scene
