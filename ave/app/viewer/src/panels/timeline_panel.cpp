// The Timeline panel: the time slider (scrubbing), play/pause, live, playback speed, and how many
// frames are shown at the cursor.
#include "window_viewer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

namespace ave::app::viewer::window_detail {

void WindowViewer::panel_timeline() {
  if (!ImGui::CollapsingHeader("Timeline", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const app::scene::Timeline& tl = feed_->timeline();
  if (tl.empty()) {
    ImGui::TextUnformatted("no frames yet");
    return;
  }
  const double length_s = static_cast<double>(tl.end_ns() - tl.start_ns()) * 1e-9;
  double t_s = static_cast<double>(playback_.cursor_ns(tl) - tl.start_ns()) * 1e-9;
  const double zero = 0;
  if (ImGui::SliderScalar("Time", ImGuiDataType_Double, &t_s, &zero, &length_s, "%.1f s"))
    playback_.scrub(tl, tl.start_ns() + static_cast<std::int64_t>(std::llround(t_s * 1e9)));
  if (ImGui::Button(playback_.playing() ? "Pause" : "Play")) {
    if (playback_.playing()) playback_.pause();
    else playback_.play(tl);
  }
  ImGui::SameLine();
  if (ImGui::Button("Live")) playback_.go_live();
  ImGui::SameLine();
  double speed = playback_.speed();
  const double s_min = 0.1, s_max = 1000;
  if (ImGui::SliderScalar("Speed", ImGuiDataType_Double, &speed, &s_min, &s_max, "%.1fx", ImGuiSliderFlags_Logarithmic))
    playback_.set_speed(std::max(speed, 0.1));
  ImGui::TextUnformatted(fmt::format("{}  {} of {} frames at this time{}", playback_.live() ? "LIVE" : time_label(playback_.cursor_ns(tl), tl.start_ns()),
                                     playback_.frames_at_cursor(tl).size(), tl.frames().size(),
                                     source_ != nullptr ? "  (" + source_->describe() + ")" : std::string())
                             .c_str());
}

} // namespace ave::app::viewer::window_detail
