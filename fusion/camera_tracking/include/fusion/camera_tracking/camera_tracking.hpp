#pragma once
// From a camera's frames to world tracks: detect (worker threads), place each ground contact
// through the camera into the world, link the sightings over time (WorldTracker), and give each
// track's boxes and ground positions per frame. `ave track mot` runs it on a calibrated image
// sequence (PETS 2009, MOTChallenge naming); the simulator tests run it on synthetic cameras.
#include "ave/perception/detect/detector.hpp"
#include "fusion/placement/placement.hpp"
#include "fusion/tracking/world_tracker.hpp"
#include "ave/world/raycast/raycaster.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ave::fusion::camera_tracking {

// An image file of a sequence and its frame number: the number in its name (000042.jpg is 42),
// as MOTChallenge names them.
struct NumberedFrame {
  int frame = 0;
  std::filesystem::path path;
};
// The image files (.jpg, .jpeg, .png) of `dir` whose stem is a number, by frame number. Throws
// ave::base::core::InputError naming the directory when it cannot be read, holds no such file, or two files
// share a number.
std::vector<NumberedFrame> list_numbered_frames(const std::filesystem::path& dir);

// One frame's detections, with an appearance descriptor per detection (same order).
struct FrameDetections {
  int frame = 0;
  std::vector<perception::detect::Detection> detections;
  std::vector<std::vector<float>> appearance;
  std::int64_t detect_ns = 0;  // wall time of detect() on this frame
};

// Detects in every frame with `workers` threads (each with its own Detector from `options`),
// results in frame order. `progress(done, total)` is called from the caller's thread. A frame
// that cannot be read is an ave::base::core::InputError naming it (nothing else is lost: earlier results
// are not returned either, since a sequence with a hole scores as if the tracker failed there).
std::vector<FrameDetections> detect_frames(const std::vector<NumberedFrame>& frames,
                                           const perception::detect::DetectorOptions& options, int workers,
                                           const std::function<void(std::size_t, std::size_t)>& progress = {});

// The tracker for a video camera (every frame, 5-30 fps): a track is confirmed after 5 sightings
// rather than 3, since at video rates a false alarm easily repeats 3 times but seldom 5, and the
// offline output keeps the sightings that led to a confirmation anyway.
fusion::tracking::TrackerOptions video_tracker_options();

struct CameraTrackingOptions {
  // Sequence frame rate, frames per second: frame n is at (n - 1) / fps seconds.
  double fps = 7.0;
  // Sightings whose box height contradicts the cast range (placement's range check) are
  // dropped: a 1.2 m sign post is not a person, and a box cut by another person is not either.
  bool drop_range_inconsistent = true;
  // Boxes cut by the image border (within truncation_margin_px of an edge) are tracked but not
  // reported: their box is not the object's box, and annotations (PETS, MOTChallenge's PETS09)
  // leave such people out until they are wholly in view.
  bool report_truncated = false;
  double truncation_margin_px = 2.0;
  // Offline only: gaps of up to this many frames inside a track are filled by linear
  // interpolation of its boxes and ground positions (0: never).
  int max_interpolation_gap_frames = 10;
  // Offline only: each reported box is the mean of its track's boxes within this many frames
  // either side (0: the detector's box as is). Detector boxes jitter from frame to frame by more
  // than people change shape; a short centred mean follows the person and drops the jitter.
  int smooth_box_half_window_frames = 2;
  // Sightings of confirmed tracks only; tentative points that led to a confirmation count too.
  fusion::placement::PlacementOptions placement;
  fusion::tracking::TrackerOptions tracker = video_tracker_options();

  nlohmann::json to_json() const;  // (placement options are printed by their own keys)
};

struct TrackedBox {
  int frame = 0;
  std::int64_t track_id = 0;
  std::string label;
  perception::detect::BoxPx box;
  double confidence = 0;
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();  // the track's filtered ground position
  bool interpolated = false;
  bool truncated = false;  // cut by the image border (reported only with report_truncated)
};

struct TrackingStats {
  std::size_t frames = 0;
  std::size_t detections = 0;
  std::size_t placed = 0;
  std::size_t dropped_range = 0;       // placed, but box height contradicts the range
  std::map<std::string, std::size_t> not_placed;  // by placement status (no_hit, wall_hit, ...)
  std::size_t tracked = 0;             // sightings that ended in a confirmed track
  std::size_t interpolated = 0;        // boxes added by gap filling
  std::size_t truncated = 0;           // tracked boxes not reported because cut by the image border
  std::size_t tracks = 0;
  nlohmann::json to_json() const;
};

struct TrackingOutput {
  std::vector<TrackedBox> boxes;  // by frame, then track id
  TrackingStats stats;
};

// Places and tracks the detections of one fixed camera (frames in increasing order).
TrackingOutput track_camera_frames(const fusion::placement::PixelCamera& camera,
                                   const Eigen::Matrix<double, 6, 6>& pose_covariance,
                                   const world::raycast::WorldRaycaster& world, const std::vector<FrameDetections>& frames,
                                   const CameraTrackingOptions& options);

} // namespace ave::fusion::camera_tracking
