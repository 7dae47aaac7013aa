// The View panel: fit and tour, field of view and fly speed, what is drawn (lighting,
// projections, baked textures, frusta, surface style), bake & save, blending, photo overlay alpha.
#include "window_viewer.hpp"

namespace ave::app::viewer::window_detail {

void WindowViewer::panel_view() {
  if (!ImGui::CollapsingHeader("View", ImGuiTreeNodeFlags_DefaultOpen)) return;
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_.get(), &w, &h);
  if (ImGui::Button("Fit area (F)")) fit(w, h);
  ImGui::SameLine();
  if (ImGui::Checkbox("Tour (T)", &tour_active_)) tour_start_s_ = glfwGetTime();
  ImGui::TextUnformatted("Left drag: orbit  Shift/middle drag: pan  wheel: zoom\nRight drag: look  WASD/QE: fly (Shift: faster)\nN/P: next/previous camera  Space: play  H: hide panels");
  double hfov = camera_.hfov_deg();
  const double hfov_min = 5, hfov_max = 150;
  if (ImGui::SliderScalar("Field of view", ImGuiDataType_Double, &hfov, &hfov_min, &hfov_max, "%.1f deg")) camera_.set_hfov_deg(hfov);
  const double speed_min = 0.5, speed_max = 1000;
  ImGui::SliderScalar("Fly speed", ImGuiDataType_Double, &fly_speed_mps_, &speed_min, &speed_max, "%.1f m/s",
                      ImGuiSliderFlags_Logarithmic);
  ImGui::Checkbox("Lighting", &draw_.lighting);
  ImGui::SameLine();
  ImGui::Checkbox("Projections", &draw_.projectors);
  ImGui::SameLine();
  ImGui::Checkbox("Baked", &draw_.baked_textures);
  if (o_.database) {
    ImGui::SameLine();
    if (ImGui::Button("Bake & save")) bake_and_save();
  }
  ImGui::Checkbox("Frusta", &draw_.frusta);
  if (draw_.frusta) {
    const double len_min = 1, len_max = 200;
    ImGui::SliderScalar("Frustum length", ImGuiDataType_Double, &draw_.frustum_length_m, &len_min, &len_max, "%.0f m");
  }
  const char* styles[] = {"OSM colours", "Procedural facades", "Plain"};
  int style = static_cast<int>(draw_.style);
  if (ImGui::Combo("Surfaces", &style, styles, 3)) draw_.style = static_cast<app::render::SurfaceStyle>(style);
  ImGui::TextUnformatted("Blending");
  bool blend_changed = false;
  const double hl_min = 1, hl_max = 86400, pw_min = 0, pw_max = 8;
  blend_changed |= ImGui::SliderScalar("Recency half-life", ImGuiDataType_Double, &blend_.recency_half_life_s, &hl_min,
                                       &hl_max, "%.0f s", ImGuiSliderFlags_Logarithmic);
  blend_changed |= ImGui::SliderScalar("Angle power", ImGuiDataType_Double, &blend_.angle_power, &pw_min, &pw_max, "%.2f");
  blend_changed |= ImGui::SliderScalar("Resolution power", ImGuiDataType_Double, &blend_.resolution_power, &pw_min,
                                       &pw_max, "%.2f");
  if (blend_changed) renderer_->set_blend(blend_);
  ImGui::SliderFloat("Photo overlay", &photo_alpha_, 0.0f, 1.0f, "alpha %.2f");
}

} // namespace ave::app::viewer::window_detail
