// Where the windowed viewer's camera goes: fit to the area of interest, jump to (look through) a
// frame, step through the frames at the timeline's cursor, and the tour, which flies through the
// frames' viewpoints on its own.
#include "window_viewer.hpp"

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace ave::app::viewer::window_detail {

void WindowViewer::fit(int w, int h) {
  if (w > 0 && h > 0 && !bounds_.isEmpty()) camera_.fit(bounds_, static_cast<double>(w) / h);
  overlay_frame_.reset();
}

void WindowViewer::jump_to(std::int64_t frame_id) {
  const FeedEntry* e = feed_->find(frame_id);
  if (e == nullptr) return;
  // While aligning this frame, its edited camera is the one to look through.
  if (alignment_ && alignment_->original().frame_id == frame_id) {
    camera_.jump_to(alignment_->pose(), alignment_->intrinsics(), 30.0);
  } else {
    camera_.jump_to(e->frame.pose, e->frame.intrinsics, 30.0);
  }
  overlay_frame_ = frame_id;
  selected_ = frame_id;
}

void WindowViewer::step_camera(int direction) {
  const auto frames = playback_.frames_at_cursor(feed_->timeline());
  if (frames.empty()) return;
  std::ptrdiff_t i = -1;
  for (std::size_t k = 0; k < frames.size(); ++k)
    if (selected_ && frames[k]->frame_id == *selected_) i = static_cast<std::ptrdiff_t>(k);
  const auto n = static_cast<std::ptrdiff_t>(frames.size());
  i = i < 0 ? (direction > 0 ? 0 : n - 1) : ((i + direction) % n + n) % n;
  jump_to(frames[static_cast<std::size_t>(i)]->frame_id);
}

void WindowViewer::update_tour(double now_s, int fb_w, int fb_h) {
  if (!tour_active_ || fb_w <= 0 || fb_h <= 0) return;
  const auto& frames = feed_->timeline().frames();
  const double aspect = static_cast<double>(fb_w) / fb_h;
  // The tour is a function of its viewpoints and the time: rebuilt only when frames arrive.
  if (!tour_ || tour_frames_ != frames.size() || tour_aspect_ != aspect) {
    if (bounds_.isEmpty()) return;
    std::vector<TourViewpoint> vps;
    for (const auto& f : frames) {
      if (f.intrinsics.width_px <= 0 || f.intrinsics.fx_px <= 0) continue;
      vps.push_back({f.frame_id, f.pose, f.intrinsics.hfov_deg()});
    }
    TourOptions topts;
    topts.aspect = aspect;
    tour_.emplace(std::move(vps), bounds_, topts);
    tour_frames_ = frames.size();
    tour_aspect_ = aspect;
  }
  const TourView v = tour_->at(now_s - tour_start_s_);
  const FeedEntry* at = v.at_frame_id ? feed_->find(*v.at_frame_id) : nullptr;
  if (at != nullptr) {
    camera_.jump_to(at->frame.pose, at->frame.intrinsics, 30.0);
    overlay_frame_.reset();  // the tour shows the projection, not the flat photo
  } else {
    camera_.set_pose(v.pose, v.hfov_deg);
    overlay_frame_.reset();
  }
}

} // namespace ave::app::viewer::window_detail
