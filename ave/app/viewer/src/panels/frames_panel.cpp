// The Frames panel: the frames shown at the timeline's cursor, each selectable, with its photo's
// opacity and a button to look through it.
#include "window_viewer.hpp"

#include <cstdint>
#include <string>

namespace ave::app::viewer::window_detail {


void WindowViewer::panel_frames() {
  if (!ImGui::CollapsingHeader("Frames", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const app::scene::Timeline& tl = feed_->timeline();
  const auto frames = playback_.frames_at_cursor(tl);
  if (frames.empty()) ImGui::TextUnformatted("none at this time");
  if (feed_->unreadable_images() > 0)
    ImGui::TextUnformatted(fmt::format("{} photos could not be read", feed_->unreadable_images()).c_str());
  ImGui::BeginChild("frame list", ImVec2(0, 220), true);
  for (const app::scene::PosedFrame* f : frames) {
    const FeedEntry* e = feed_->find(f->frame_id);
    if (e == nullptr) continue;
    ImGui::PushID(static_cast<int>(f->frame_id));
    const std::string label = fmt::format("#{} {} {} [{}{}]{}", f->frame_id, time_label(f->time_ns, tl.start_ns()),
                                          f->label, app::scene::to_string(f->pose_kind), f->pose_partial ? ", partial" : "",
                                          e->image.empty() ? " (no photo)" : "");
    if (ImGui::Selectable(label.c_str(), selected_ == f->frame_id, ImGuiSelectableFlags_AllowDoubleClick)) {
      selected_ = f->frame_id;
      if (ImGui::IsMouseDoubleClicked(ImGuiMouseButton_Left)) jump_to(f->frame_id);
    }
    if (!e->image.empty()) {
      float opacity = e->opacity;
      ImGui::SetNextItemWidth(140);
      if (ImGui::SliderFloat("opacity", &opacity, 0.0f, 1.0f, "%.2f")) feed_->set_opacity(f->frame_id, opacity);
      ImGui::SameLine();
    }
    if (ImGui::SmallButton("view")) jump_to(f->frame_id);
    ImGui::PopID();
  }
  ImGui::EndChild();
}

} // namespace ave::app::viewer::window_detail
