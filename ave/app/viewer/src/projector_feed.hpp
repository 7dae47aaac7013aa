#pragma once
// Frames from a FrameSource become the renderer's projectors: each new (or re-posed) frame's
// image is read (render::read_image, EXIF orientation applied), downsampled once, and set as a
// projector before the next draw. The viewer's window and the headless snapshots share this.
#include "ave/app/render/scene_renderer.hpp"
#include "ave/app/scene/posed_frame.hpp"
#include "ave/app/scene/timeline.hpp"

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

namespace ave::app::viewer {

struct FeedEntry {
  app::scene::PosedFrame frame;             // as the source gave it (latest pose)
  app::render::Rgba8Image image;            // downsampled photo; empty when the frame has none or it is unreadable
  world::camera::CameraIntrinsics intrinsics;  // for `image` (frame.intrinsics scaled to its size)
  float opacity = 1.0f;
  bool projecting = false;             // currently a projector in the renderer
  bool edited = false;                 // a manual-alignment edit replaces the pose in the renderer
};

class ProjectorFeed {
public:
  ProjectorFeed(app::render::SceneRenderer& renderer, int max_side_px);

  // Takes one poll's frames: adds them to the timeline and sets (or replaces) their projectors.
  // An image already read for the same frame and path is reused (a new pose costs no decode).
  // Returns how many frames were new or changed.
  std::size_t ingest(const std::vector<app::scene::PosedFrame>& frames);

  void set_opacity(std::int64_t frame_id, float opacity);
  // Shows `frame` (an edited copy of a frame already fed) in place of its projector, or with
  // nullopt restores the source's pose.
  void set_edit(std::int64_t frame_id, const std::optional<app::scene::PosedFrame>& frame);

  const std::map<std::int64_t, FeedEntry>& entries() const { return entries_; }
  const FeedEntry* find(std::int64_t frame_id) const;
  const app::scene::Timeline& timeline() const { return timeline_; }
  // Widens the timeline to `t_ns` without a frame (a track's sightings).
  void include_time(std::int64_t t_ns) { timeline_.include(t_ns); }
  std::size_t unreadable_images() const { return unreadable_; }
  std::size_t frames_without_image() const { return without_image_; }
  std::size_t projector_count() const;

private:
  void upload(FeedEntry& entry, const app::scene::PosedFrame& posed);
  app::render::SceneRenderer& renderer_;
  int max_side_px_;
  std::map<std::int64_t, FeedEntry> entries_;
  app::scene::Timeline timeline_;
  std::size_t unreadable_ = 0, without_image_ = 0;
};

} // namespace ave::app::viewer
