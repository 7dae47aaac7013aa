// Frames -> projectors; see projector_feed.hpp.
#include "projector_feed.hpp"

#include "ave/base/core/error.hpp"
#include "ave/app/render/image.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace ave::app::viewer {

ProjectorFeed::ProjectorFeed(app::render::SceneRenderer& renderer, int max_side_px)
    : renderer_(renderer), max_side_px_(std::max(16, max_side_px)) {}

std::size_t ProjectorFeed::projector_count() const {
  return static_cast<std::size_t>(std::count_if(entries_.begin(), entries_.end(), [](const auto& e) { return e.second.projecting; }));
}

const FeedEntry* ProjectorFeed::find(std::int64_t frame_id) const {
  const auto it = entries_.find(frame_id);
  return it == entries_.end() ? nullptr : &it->second;
}

void ProjectorFeed::upload(FeedEntry& entry, const app::scene::PosedFrame& posed) {
  if (entry.image.empty()) return;
  app::render::Projector p;
  p.frame_id = posed.frame_id;
  p.time_ns = posed.time_ns;
  p.intrinsics = posed.intrinsics.scaled_to(entry.image.width_px, entry.image.height_px);
  p.pose = posed.pose;
  p.image = entry.image;  // the renderer keeps its own copy; ours is for the photo overlay
  p.opacity = entry.opacity;
  renderer_.set_projector(std::move(p));
  entry.projecting = true;
}

std::size_t ProjectorFeed::ingest(const std::vector<app::scene::PosedFrame>& frames) {
  std::size_t changed = 0;
  for (const app::scene::PosedFrame& f : frames) {
    auto [it, inserted] = entries_.try_emplace(f.frame_id);
    FeedEntry& e = it->second;
    const bool same_image = !inserted && e.frame.image_path == f.image_path && !e.image.empty();
    e.frame = f;
    timeline_.add(f);
    ++changed;
    if (!same_image) {
      e.image = {};
      if (f.image_path.empty()) {
        if (inserted) ++without_image_;
      } else {
        try {
          // Downsampled once on arrival: the renderer and the overlay never see the full photo.
          e.image = app::render::downsample_to(app::render::read_image(f.image_path), max_side_px_);
        } catch (const base::core::InputError& err) {
          ++unreadable_;
          spdlog::warn("frame {}: {} (shown without its photo)", f.frame_id, err.what());
        }
      }
      if (!e.image.empty()) e.intrinsics = f.intrinsics.scaled_to(e.image.width_px, e.image.height_px);
    }
    if (e.image.empty()) {
      if (e.projecting) renderer_.remove_projector(f.frame_id);
      e.projecting = false;
      continue;
    }
    // While the operator edits this frame, the edit stays on screen; the source's pose is kept
    // and comes back when the edit ends.
    if (!e.edited) upload(e, f);
  }
  return changed;
}

void ProjectorFeed::set_opacity(std::int64_t frame_id, float opacity) {
  const auto it = entries_.find(frame_id);
  if (it == entries_.end()) return;
  it->second.opacity = std::clamp(opacity, 0.0f, 1.0f);
  if (it->second.projecting) renderer_.set_projector_opacity(frame_id, it->second.opacity);
}

void ProjectorFeed::set_edit(std::int64_t frame_id, const std::optional<app::scene::PosedFrame>& frame) {
  const auto it = entries_.find(frame_id);
  if (it == entries_.end()) return;
  FeedEntry& e = it->second;
  e.edited = frame.has_value();
  upload(e, frame ? *frame : e.frame);
}

} // namespace ave::app::viewer
