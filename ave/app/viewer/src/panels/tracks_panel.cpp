// The Tracks panel: counts, show/lines/time labels, classes (with their colours), the time window
// and the track list (click: highlight, double-click: fly to the track).
#include "window_viewer.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace ave::app::viewer::window_detail {

void WindowViewer::panel_tracks() {
  if (!ImGui::CollapsingHeader("Tracks", ImGuiTreeNodeFlags_DefaultOpen)) return;
  if (!track_source_) {
    ImGui::TextUnformatted(o_.database ? "tracks off (--no-tracks)" : "no store (--db): no tracks");
    return;
  }
  TrackControls& c = track_controls_;
  ImGui::TextUnformatted(fmt::format("{} tracks, {} sightings, {} shown", tracks_.tracks().size(), tracks_.sighting_count(),
                                     shown_tracks_.size())
                             .c_str());
  ImGui::Checkbox("Show", &c.show);
  ImGui::SameLine();
  ImGui::Checkbox("Lines", &c.lines);
  ImGui::SameLine();
  ImGui::Checkbox("Time labels", &c.labels);
  for (auto& entry : c.classes) {
    // A named reference, not a structured binding: clang 14 cannot capture bindings in lambdas.
    const std::string& name = entry.first;
    bool& on = entry.second;
    const auto rgba = class_colour(name);
    ImGui::ColorButton(("##colour " + name).c_str(), ImVec4(rgba[0], rgba[1], rgba[2], rgba[3]),
                       ImGuiColorEditFlags_NoTooltip | ImGuiColorEditFlags_NoPicker, ImVec2(12, 12));
    ImGui::SameLine();
    const std::size_t n = static_cast<std::size_t>(std::count_if(
        tracks_.tracks().begin(), tracks_.tracks().end(), [&](const app::scene::Track& t) { return t.object_class == name; }));
    ImGui::Checkbox(fmt::format("{} ({})", name, n).c_str(), &on);
  }
  const app::scene::Timeline& tl = feed_->timeline();
  if (ImGui::Checkbox("Time window", &c.window) && c.window) {
    c.from_ns = tl.start_ns();  // the whole session at first; narrowed with the sliders
    c.to_ns = tl.end_ns();
  }
  if (c.window && !tl.empty()) {
    const double length_s = static_cast<double>(tl.end_ns() - tl.start_ns()) * 1e-9;
    double from_s = static_cast<double>(c.from_ns - tl.start_ns()) * 1e-9;
    double to_s = static_cast<double>(c.to_ns - tl.start_ns()) * 1e-9;
    const double zero = 0;
    if (ImGui::SliderScalar("From", ImGuiDataType_Double, &from_s, &zero, &length_s, "%.1f s"))
      c.from_ns = tl.start_ns() + static_cast<std::int64_t>(std::llround(from_s * 1e9));
    if (ImGui::SliderScalar("To", ImGuiDataType_Double, &to_s, &zero, &length_s, "%.1f s"))
      c.to_ns = tl.start_ns() + static_cast<std::int64_t>(std::llround(to_s * 1e9));
  }
  ImGui::BeginChild("track list", ImVec2(0, 160), true);
  for (const app::scene::Track& t : tracks_.tracks()) {
    ImGui::PushID(static_cast<int>(t.track_id));
    const std::string span =
        t.sightings.empty() ? std::string("no sightings")
                            : fmt::format("{} .. {}", sighting_time_text(t.sightings.front(), tl.start_ns()),
                                          sighting_time_text(t.sightings.back(), tl.start_ns()));
    const std::string label = fmt::format("#{} {}  {} pts  {}", t.track_id, t.label, t.sightings.size(), span);
    if (ImGui::Selectable(label.c_str(), c.selected == t.track_id, ImGuiSelectableFlags_AllowDoubleClick)) {
      c.selected = c.selected == t.track_id ? std::nullopt : std::optional<std::int64_t>(t.track_id);
      if (ImGui::IsMouseDoubleClicked(ImGuiMouseButton_Left) && !t.sightings.empty()) {
        // To where its marker is now (else its last sighting).
        Eigen::Vector3d at = t.sightings.back().p_W_m;
        for (const app::scene::ShownTrack& s : shown_tracks_)
          if (s.track->track_id == t.track_id) at = s.current().p_W_m;
        camera_.focus(at, std::clamp(camera_.distance_m(), 30.0, 150.0));
        c.selected = t.track_id;
        overlay_frame_.reset();
      }
    }
    ImGui::PopID();
  }
  ImGui::EndChild();
  ImGui::TextUnformatted("click: highlight  double-click: fly to it");
}

} // namespace ave::app::viewer::window_detail
