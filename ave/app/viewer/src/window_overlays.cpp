// What the windowed viewer draws over the rendered world: the photo of the frame the camera looks
// through (a GL texture in ImGui's background draw list, at the photo's rectangle), the tracks'
// lines and markers (the renderer's overlay) and their time labels (ImGui text).
#include "window_viewer.hpp"

#include <cstdint>
#include <optional>
#include <utility>

namespace ave::app::viewer::window_detail {

void WindowViewer::draw_overlay(int fb_w, int fb_h) {
  if (!overlay_frame_ || photo_alpha_ <= 0.0f) return;
  const auto rect = camera_.photo_rect(fb_w, fb_h);
  const FeedEntry* e = feed_->find(*overlay_frame_);
  if (!rect || e == nullptr || e->image.empty()) return;
  if (overlay_texture_frame_ != overlay_frame_) {
    overlay_texture_ = GlTexture(e->image);
    overlay_texture_frame_ = overlay_frame_;
  }
  // ImGui works in window coordinates; the camera in framebuffer pixels (HiDPI may differ).
  const ImVec2 scale = ImGui::GetIO().DisplayFramebufferScale;
  const float sx = scale.x > 0 ? scale.x : 1.0f, sy = scale.y > 0 ? scale.y : 1.0f;
  ImGui::GetBackgroundDrawList()->AddImage(
      overlay_texture_.imgui_id(), ImVec2(static_cast<float>(rect->x0) / sx, static_cast<float>(rect->y0) / sy),
      ImVec2(static_cast<float>(rect->x1) / sx, static_cast<float>(rect->y1) / sy), ImVec2(0, 0), ImVec2(1, 1),
      ImGui::GetColorU32(ImVec4(1.0f, 1.0f, 1.0f, photo_alpha_)));
}

void WindowViewer::update_track_overlay(std::optional<std::int64_t> at_time_ns) {
  shown_tracks_.clear();
  if (track_controls_.show) shown_tracks_ = tracks_.shown(track_controls_.filter(at_time_ns));
  track_style_.lines = track_controls_.lines;
  track_style_.selected_track = track_controls_.selected;
  TrackPrimitives prims = track_primitives(shown_tracks_, track_style_);
  renderer_->set_overlay_lines(std::move(prims.lines));
  renderer_->set_overlay_markers(prims.markers_and_dots());
}

void WindowViewer::draw_time_labels(const app::render::ViewCamera& camera) {
  if (!track_controls_.show || !track_controls_.labels || shown_tracks_.empty()) return;
  const ImVec2 scale = ImGui::GetIO().DisplayFramebufferScale;
  const float sx = scale.x > 0 ? scale.x : 1.0f, sy = scale.y > 0 ? scale.y : 1.0f;
  const std::int64_t origin = feed_->timeline().start_ns();
  ImDrawList* dl = ImGui::GetBackgroundDrawList();
  for (const TimeLabel& l : time_labels(shown_tracks_, camera, origin, track_style_.lift_m)) {
    // Below and right of the sighting (the pin's diamond is above the current one, the line
    // runs through it), with a dark shadow so the text reads on sky, walls and terrain alike.
    const ImVec2 at(static_cast<float>(l.pixel.x()) / sx + 6.0f, static_cast<float>(l.pixel.y()) / sy + 3.0f);
    dl->AddText(ImVec2(at.x + 1, at.y + 1), IM_COL32(0, 0, 0, 220), l.text.c_str());
    dl->AddText(at, l.current ? IM_COL32(255, 255, 255, 255) : IM_COL32(230, 230, 230, 210), l.text.c_str());
  }
}

} // namespace ave::app::viewer::window_detail
