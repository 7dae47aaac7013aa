#pragma once
// What the viewer and the renderer are fed: frames with a camera pose in a world frame W, from a
// store now and from the daemon's live stream later, behind one interface. GL-free.
#include "ave/world/camera/camera_model.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace ave::app::scene {

enum class PoseKind { exif, ekf, manual, synthetic, reconstruction };
const char* to_string(PoseKind kind);

// One frame as the viewer shows it.
struct PosedFrame {
  std::int64_t frame_id = 0;       // the store's frame id (or the stream's), unique per source
  std::int64_t time_ns = 0;        // UTC ns when known, else the session's host ns: one clock per source
  std::filesystem::path image_path;  // the image file (store image, or a file); empty: no image
  world::camera::CameraIntrinsics intrinsics;  // for the image as stored (EXIF orientation applied)
  world::camera::CameraPose pose;              // T_W_C
  PoseKind pose_kind = PoseKind::exif;
  std::optional<std::array<double, 36>> covariance;  // [δθ_C rad, δp_W m], row-major
  // Whether the pose is only partly known (EXIF position and compass, no tilt): the viewer
  // offers manual alignment for these first.
  bool pose_partial = false;
  std::string label;  // for people: file name, device
};

// Producer-to-viewer boundary. poll() is called by the viewer thread once per displayed frame and
// returns frames that are new (or whose pose changed) since the previous poll, in time order.
class FrameSource {
public:
  virtual ~FrameSource() = default;
  virtual std::vector<PosedFrame> poll() = 0;
  virtual std::string describe() const = 0;  // "store /x/ave.db (world 'monaco')", "live /run/aved.sock"
};

} // namespace ave::app::scene
