// The viewer's one ImGui window ("AVE"): frame rate and projector count, then the panels in
// their order, one file each in this folder.
#include "window_viewer.hpp"

namespace ave::app::viewer::window_detail {

void WindowViewer::panels() {
  ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize(ImVec2(420, 640), ImGuiCond_FirstUseEver);
  ImGui::Begin("AVE");
  ImGui::TextUnformatted(fmt::format("{:.0f} fps, {} projectors", ImGui::GetIO().Framerate, feed_->projector_count()).c_str());
  panel_view();
  panel_timeline();
  panel_frames();
  panel_alignment();
  panel_tracks();
  ImGui::End();
}

} // namespace ave::app::viewer::window_detail
