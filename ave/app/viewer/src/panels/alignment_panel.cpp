// The Manual alignment panel: pick a frame (partial poses first), nudge its position, angles and
// field of view (each edit shown at once through the feed), then save it as a manual pose in the
// store, reset or cancel.
#include "window_viewer.hpp"

#include <cstddef>
#include <cstdint>
#include <exception>
#include <optional>

namespace ave::app::viewer::window_detail {

void WindowViewer::apply_edit() {
  const std::int64_t id = alignment_->original().frame_id;
  const app::scene::PosedFrame edited = alignment_->edited_frame();
  feed_->set_edit(id, edited);
  if (camera_.locked_to_camera() && overlay_frame_ == id) camera_.jump_to(edited.pose, edited.intrinsics, 30.0);
}

void WindowViewer::panel_alignment() {
  if (!ImGui::CollapsingHeader("Manual alignment", ImGuiTreeNodeFlags_DefaultOpen)) return;
  if (!alignment_) {
    // Offer the partial poses first.
    const app::scene::Timeline& tl = feed_->timeline();
    std::size_t partial = 0;
    for (const auto& f : tl.frames()) partial += f.pose_partial ? 1 : 0;
    ImGui::TextUnformatted(fmt::format("{} frames with a partial pose (position + compass only)", partial).c_str());
    const FeedEntry* e = selected_ ? feed_->find(*selected_) : nullptr;
    if (e == nullptr) {
      ImGui::TextUnformatted("select a frame to align it");
      if (partial > 0 && ImGui::Button("Align the first partial pose")) {
        for (const auto& f : tl.frames())
          if (f.pose_partial) {
            selected_ = f.frame_id;
            break;
          }
      }
      return;
    }
    if (ImGui::Button(fmt::format("Align frame #{}", e->frame.frame_id).c_str())) {
      alignment_.emplace(world_, e->frame);
      jump_to(e->frame.frame_id);
      status_.clear();
    }
    return;
  }
  ManualAlignment& a = *alignment_;
  AlignmentEdit& ed = a.edit();
  ImGui::TextUnformatted(fmt::format("frame #{} {} (was {}{})", a.original().frame_id, a.original().label,
                                     app::scene::to_string(a.original().pose_kind), a.original().pose_partial ? ", partial" : "")
                             .c_str());
  bool changed = false;
  const double off_min = -500, off_max = 500;
  changed |= ImGui::DragScalar("East (m)", ImGuiDataType_Double, &ed.east_m, 0.05f, &off_min, &off_max, "%.2f");
  changed |= ImGui::DragScalar("North (m)", ImGuiDataType_Double, &ed.north_m, 0.05f, &off_min, &off_max, "%.2f");
  changed |= ImGui::DragScalar("Up (m)", ImGuiDataType_Double, &ed.up_m, 0.05f, &off_min, &off_max, "%.2f");
  const double yaw_min = -360, yaw_max = 720, pitch_min = -89.9, pitch_max = 89.9, roll_min = -180, roll_max = 180;
  changed |= ImGui::DragScalar("Yaw (deg, true north)", ImGuiDataType_Double, &ed.angles.yaw_deg, 0.1f, &yaw_min, &yaw_max, "%.2f");
  changed |= ImGui::DragScalar("Pitch (deg, up)", ImGuiDataType_Double, &ed.angles.pitch_deg, 0.1f, &pitch_min, &pitch_max, "%.2f");
  changed |= ImGui::DragScalar("Roll (deg, clockwise)", ImGuiDataType_Double, &ed.angles.roll_deg, 0.1f, &roll_min, &roll_max, "%.2f");
  const double fov_min = 5, fov_max = 150;
  changed |= ImGui::DragScalar("Field of view (deg)", ImGuiDataType_Double, &ed.hfov_deg, 0.1f, &fov_min, &fov_max, "%.2f");
  if (ImGui::Button("Reset")) {
    a.reset();
    changed = true;
  }
  if (changed) apply_edit();
  ImGui::SameLine();
  if (ImGui::Button("View")) jump_to(a.original().frame_id);
  ImGui::SameLine();
  const bool can_save = o_.database.has_value();
  if (!can_save) ImGui::BeginDisabled();
  if (ImGui::Button("Save")) {
    try {
      const std::int64_t pose_id =
          save_manual_alignment(*o_.database, world_, o_.world_name, a.original().frame_id, a.pose(), a.intrinsics());
      status_ = fmt::format("saved manual pose {} of frame #{}", pose_id, a.original().frame_id);
      spdlog::info("viewer: {}", status_);
      // The saved pose is the frame's pose now; the store source reports it again on a later poll.
      const app::scene::PosedFrame saved = a.edited_frame();
      feed_->ingest({saved});
      feed_->set_edit(saved.frame_id, std::nullopt);
      alignment_.reset();
    } catch (const std::exception& e) {
      status_ = fmt::format("save failed: {}", e.what());
      spdlog::error("viewer: {}", status_);
    }
  }
  if (!can_save) {
    ImGui::EndDisabled();
    ImGui::SameLine();
    ImGui::TextUnformatted("(no --db: cannot save)");
  }
  if (alignment_) {
    ImGui::SameLine();
    if (ImGui::Button("Cancel")) {
      feed_->set_edit(alignment_->original().frame_id, std::nullopt);
      alignment_.reset();
    }
  }
  if (!status_.empty()) ImGui::TextWrapped("%s", status_.c_str());
}

} // namespace ave::app::viewer::window_detail
