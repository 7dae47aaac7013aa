// The windowed viewer: GLFW window with an OpenGL 3.3 core context (libepoxy resolves GL),
// SceneRenderer drawing into the default framebuffer, Dear ImGui panels on top. Every GLFW,
// ImGui and GL resource is owned by an RAII object (window_raii.hpp); GLFW callbacks reach their
// state through the window user pointer, never through globals. WindowViewer is declared in
// window_viewer.hpp.
#include "window_viewer.hpp"

#include "ave/core/error.hpp"
#include "ave/projection/baked_store.hpp"
#include "ave/store/store.hpp"
#include "ave/store/world_records.hpp"
#include "ave/viewer/key_bindings.hpp"
#include "ave/viewer/wall_layout.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ave::viewer {
namespace window_detail {
namespace {

// key_bindings.hpp spells GLFW's key codes without GLFW's header: they must agree.
static_assert(keys::space == GLFW_KEY_SPACE && keys::escape == GLFW_KEY_ESCAPE && keys::f == GLFW_KEY_F &&
              keys::h == GLFW_KEY_H && keys::n == GLFW_KEY_N && keys::p == GLFW_KEY_P && keys::q == GLFW_KEY_Q &&
              keys::t == GLFW_KEY_T && keys::mod_control == GLFW_MOD_CONTROL);

std::vector<MonitorRect> monitor_rects(GLFWmonitor** monitors, int count) {
  std::vector<MonitorRect> out;
  for (int i = 0; i < count; ++i) {
    MonitorRect r;
    glfwGetMonitorPos(monitors[i], &r.x, &r.y);
    if (const GLFWvidmode* mode = glfwGetVideoMode(monitors[i])) {
      r.width = mode->width;
      r.height = mode->height;
    }
    out.push_back(r);
  }
  return out;
}

WindowPtr create_window(const ViewerOptions& o) {
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_DEPTH_BITS, 24);
  const char* title = "AVE viewer";
  if (o.fullscreen || o.span) {
    int count = 0;
    GLFWmonitor** monitors = glfwGetMonitors(&count);
    const std::vector<MonitorRect> rects = monitor_rects(monitors, count);
    const MonitorRect r = wall_rectangle(rects, o.span, o.monitor);
    if (o.span) {
      // One borderless window over the union of the monitors (a video wall driven by one GPU).
      glfwWindowHint(GLFW_DECORATED, GLFW_FALSE);
      glfwWindowHint(GLFW_FLOATING, GLFW_TRUE);
      glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
      WindowPtr w(glfwCreateWindow(r.width, r.height, title, nullptr, nullptr));
      if (!w) throw WindowUnavailable("glfwCreateWindow failed (OpenGL 3.3 core)");
      glfwSetWindowPos(w.get(), r.x, r.y);
      glfwShowWindow(w.get());
      spdlog::info("viewer: borderless window {} spanning {} monitors", to_string(r), rects.size());
      return w;
    }
    GLFWmonitor* monitor = monitors[o.monitor];
    const GLFWvidmode* mode = glfwGetVideoMode(monitor);
    glfwWindowHint(GLFW_REFRESH_RATE, mode->refreshRate);
    WindowPtr w(glfwCreateWindow(mode->width, mode->height, title, monitor, nullptr));
    if (!w) throw WindowUnavailable("glfwCreateWindow failed (fullscreen, OpenGL 3.3 core)");
    spdlog::info("viewer: fullscreen on monitor {} ({})", o.monitor, to_string(r));
    return w;
  }
  WindowPtr w(glfwCreateWindow(o.window_width_px, o.window_height_px, title, nullptr, nullptr));
  if (!w) throw WindowUnavailable("glfwCreateWindow failed (OpenGL 3.3 core)");
  return w;
}

render::Rgba8Image read_back_buffer(int w, int h) {
  render::Rgba8Image image(w, h);
  std::vector<std::uint8_t> rows(image.rgba.size());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  // GL's rows are bottom first; images are top first.
  const std::size_t stride = static_cast<std::size_t>(w) * 4;
  for (int y = 0; y < h; ++y)
    std::copy_n(rows.data() + static_cast<std::size_t>(h - 1 - y) * stride, stride, image.rgba.data() + static_cast<std::size_t>(y) * stride);
  for (std::size_t i = 3; i < image.rgba.size(); i += 4) image.rgba[i] = 255;  // the screen is opaque
  return image;
}

} // namespace

void on_key(GLFWwindow* window, int key, int /*scancode*/, int action, int mods) {
  auto* input = static_cast<InputState*>(glfwGetWindowUserPointer(window));
  if (input != nullptr && action == GLFW_PRESS) input->presses.push_back({key, mods});
}

void on_scroll(GLFWwindow* window, double /*x*/, double y) {
  auto* input = static_cast<InputState*>(glfwGetWindowUserPointer(window));
  if (input != nullptr) input->scroll_y += y;
}

WindowViewer::WindowViewer(const ViewerOptions& o, const world::WorldModel& world, scene::FrameSource* source)
    : o_(o), world_(world), source_(source), window_(create_window(o)) {
  glfwMakeContextCurrent(window_.get());
  glfwSwapInterval(o.vsync ? 1 : 0);
  glfwSetWindowUserPointer(window_.get(), &input_);
  glfwSetKeyCallback(window_.get(), on_key);
  glfwSetScrollCallback(window_.get(), on_scroll);
  if (o.kiosk) glfwSetInputMode(window_.get(), GLFW_CURSOR, GLFW_CURSOR_HIDDEN);
  imgui_.emplace(window_.get());
  render::RendererOptions ropts;
  ropts.projector_image_max_side_px = o.projector_max_side_px;
  renderer_.emplace(world, ropts);
  feed_.emplace(*renderer_, o.projector_max_side_px);
  load_baked();
  bounds_ = area_of_interest(world);
  if (bounds_.isEmpty()) bounds_ = renderer_->world_bounds_W();
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_.get(), &w, &h);
  fit(w, h);
  fly_speed_mps_ = std::clamp(bounds_.isEmpty() ? 20.0 : bounds_.diagonal().norm() / 8.0, 2.0, 500.0);
  tour_active_ = o.tour;
  show_ui_ = !o.no_ui;
  open_tracks();
  spdlog::info("viewer: {} on {}", source_ != nullptr ? source_->describe() : std::string("world only"),
               reinterpret_cast<const char*>(glGetString(GL_RENDERER)));
}

// The store's baked textures (earlier sessions' photos painted onto the surfaces) go under the
// live projectors from the first frame on.
void WindowViewer::load_baked() {
  if (!o_.database) return;
  try {
    const store::Store db = store::Store::open(*o_.database, {store::OpenMode::read_only});
    projection::load_baked_surfaces(db, world_, *renderer_);
  } catch (const InputError& e) {
    spdlog::warn("viewer: baked textures not loaded: {}", e.what());
  }
}

// The store's tracks, re-read every tracks_refresh_s (a tracker may be writing them).
void WindowViewer::open_tracks() {
  if (!o_.database || !o_.tracks) return;
  try {
    scene::TrackLoadOptions to;
    to.session_id = o_.track_session;
    track_source_.emplace(*o_.database, world_, to);
    refresh_tracks(glfwGetTime());
  } catch (const InputError& e) {
    spdlog::warn("viewer: tracks not loaded: {}", e.what());
  }
}

void WindowViewer::refresh_tracks(double now_s) {
  if (!track_source_ || now_s < next_tracks_s_) return;
  next_tracks_s_ = now_s + o_.tracks_refresh_s;
  try {
    scene::TrackOverlay fresh = track_source_->load();
    if (fresh == tracks_) return;
    const std::size_t before = tracks_.sighting_count();
    shown_tracks_.clear();  // it points into the overlay being replaced
    tracks_ = std::move(fresh);
    track_controls_.update_classes(tracks_, o_.track_classes);
    if (const auto t = tracks_.start_ns()) feed_->include_time(*t);
    if (const auto t = tracks_.end_ns()) feed_->include_time(*t);
    spdlog::debug("viewer: {}: {} tracks, {} sightings (was {})", track_source_->describe(), tracks_.tracks().size(),
                  tracks_.sighting_count(), before);
  } catch (const std::exception& e) {
    // A store being written may be briefly busy; the next refresh tries again.
    spdlog::warn("viewer: {}: {}", track_source_->describe(), e.what());
  }
}

// Paints the projectors shown now (up to the timeline's time) into the surfaces and saves them.
void WindowViewer::bake_and_save() {
  try {
    renderer_->bake_projectors(draw_.at_time_ns);
    store::Store db = store::Store::open(*o_.database, {store::OpenMode::read_write});
    const std::int64_t world_id = store::ensure_world_record(db, world_.anchor, o_.world_name);
    const std::size_t saved = projection::save_baked_surfaces(db, world_id, *renderer_);
    status_ = fmt::format("baked and saved {} surfaces", saved);
    spdlog::info("viewer: {}", status_);
  } catch (const std::exception& e) {
    status_ = fmt::format("bake failed: {}", e.what());
    spdlog::error("viewer: {}", status_);
  }
}

WindowViewer::~WindowViewer() {
  // GL objects go before the context (the window) does.
  overlay_texture_ = GlTexture();
  feed_.reset();
  renderer_.reset();
  imgui_.reset();
  glfwSetWindowUserPointer(window_.get(), nullptr);
}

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

void WindowViewer::handle_keys(bool ui_wants_keyboard, int fb_w, int fb_h) {
  for (const KeyPress& k : input_.presses) {
    switch (key_action(k.key, k.mods, o_.kiosk, ui_wants_keyboard)) {
    case KeyAction::none: break;
    case KeyAction::quit: quit_ = true; break;
    case KeyAction::fit: fit(fb_w, fb_h); break;
    case KeyAction::next_camera: step_camera(+1); break;
    case KeyAction::previous_camera: step_camera(-1); break;
    case KeyAction::toggle_ui: show_ui_ = !show_ui_; break;
    case KeyAction::toggle_tour:
      tour_active_ = !tour_active_;
      tour_start_s_ = glfwGetTime();
      break;
    case KeyAction::play_pause:
      if (playback_.playing()) playback_.pause();
      else playback_.play(feed_->timeline());
      break;
    }
  }
  input_.presses.clear();
}

void WindowViewer::handle_mouse_and_fly(double dt_s) {
  const ImGuiIO& io = ImGui::GetIO();
  double x = 0, y = 0;
  glfwGetCursorPos(window_.get(), &x, &y);
  const double dx = have_last_cursor_ ? x - last_x_ : 0.0;
  const double dy = have_last_cursor_ ? y - last_y_ : 0.0;
  last_x_ = x;
  last_y_ = y;
  have_last_cursor_ = true;
  const double scroll = std::exchange(input_.scroll_y, 0.0);
  if (o_.kiosk || tour_active_) return;
  if (!io.WantCaptureMouse) {
    const bool shift = glfwGetKey(window_.get(), GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS;
    const bool left = glfwGetMouseButton(window_.get(), GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
    const bool right = glfwGetMouseButton(window_.get(), GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
    const bool middle = glfwGetMouseButton(window_.get(), GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
    if ((dx != 0 || dy != 0)) {
      if (middle || (left && shift)) {
        const double m_per_px = camera_.distance_m() * 0.0015;
        camera_.pan(-dx * m_per_px, dy * m_per_px);
      } else if (left) {
        camera_.orbit(dx * 0.005, dy * 0.005);
      } else if (right) {
        camera_.look(dx * 0.003, -dy * 0.003);
      }
    }
    if (scroll != 0) camera_.zoom(std::pow(0.88, scroll));
  }
  if (!io.WantCaptureKeyboard) {
    const auto down = [&](int key) { return glfwGetKey(window_.get(), key) == GLFW_PRESS ? 1.0 : 0.0; };
    const double fwd = down(GLFW_KEY_W) - down(GLFW_KEY_S);
    const double side = down(GLFW_KEY_D) - down(GLFW_KEY_A);
    const double up = down(GLFW_KEY_E) - down(GLFW_KEY_Q);
    if (fwd != 0 || side != 0 || up != 0) {
      const double speed = fly_speed_mps_ * (glfwGetKey(window_.get(), GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS ? 4.0 : 1.0);
      camera_.fly(fwd * speed * dt_s, side * speed * dt_s, up * speed * dt_s);
    }
  }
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
  if (ImGui::Combo("Surfaces", &style, styles, 3)) draw_.style = static_cast<render::SurfaceStyle>(style);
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

void WindowViewer::panel_timeline() {
  if (!ImGui::CollapsingHeader("Timeline", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const scene::Timeline& tl = feed_->timeline();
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

void WindowViewer::panel_frames() {
  if (!ImGui::CollapsingHeader("Frames", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const scene::Timeline& tl = feed_->timeline();
  const auto frames = playback_.frames_at_cursor(tl);
  if (frames.empty()) ImGui::TextUnformatted("none at this time");
  if (feed_->unreadable_images() > 0)
    ImGui::TextUnformatted(fmt::format("{} photos could not be read", feed_->unreadable_images()).c_str());
  ImGui::BeginChild("frame list", ImVec2(0, 220), true);
  for (const scene::PosedFrame* f : frames) {
    const FeedEntry* e = feed_->find(f->frame_id);
    if (e == nullptr) continue;
    ImGui::PushID(static_cast<int>(f->frame_id));
    const std::string label = fmt::format("#{} {} {} [{}{}]{}", f->frame_id, time_label(f->time_ns, tl.start_ns()),
                                          f->label, scene::to_string(f->pose_kind), f->pose_partial ? ", partial" : "",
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

void WindowViewer::apply_edit() {
  const std::int64_t id = alignment_->original().frame_id;
  const scene::PosedFrame edited = alignment_->edited_frame();
  feed_->set_edit(id, edited);
  if (camera_.locked_to_camera() && overlay_frame_ == id) camera_.jump_to(edited.pose, edited.intrinsics, 30.0);
}

void WindowViewer::panel_alignment() {
  if (!ImGui::CollapsingHeader("Manual alignment", ImGuiTreeNodeFlags_DefaultOpen)) return;
  if (!alignment_) {
    // Offer the partial poses first.
    const scene::Timeline& tl = feed_->timeline();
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
                                     scene::to_string(a.original().pose_kind), a.original().pose_partial ? ", partial" : "")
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
      const scene::PosedFrame saved = a.edited_frame();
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

void WindowViewer::update_track_overlay(std::optional<std::int64_t> at_time_ns) {
  shown_tracks_.clear();
  if (track_controls_.show) shown_tracks_ = tracks_.shown(track_controls_.filter(at_time_ns));
  track_style_.lines = track_controls_.lines;
  track_style_.selected_track = track_controls_.selected;
  TrackPrimitives prims = track_primitives(shown_tracks_, track_style_);
  renderer_->set_overlay_lines(std::move(prims.lines));
  renderer_->set_overlay_markers(prims.markers_and_dots());
}

void WindowViewer::draw_time_labels(const render::ViewCamera& camera) {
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
        tracks_.tracks().begin(), tracks_.tracks().end(), [&](const scene::Track& t) { return t.object_class == name; }));
    ImGui::Checkbox(fmt::format("{} ({})", name, n).c_str(), &on);
  }
  const scene::Timeline& tl = feed_->timeline();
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
  for (const scene::Track& t : tracks_.tracks()) {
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
        for (const scene::ShownTrack& s : shown_tracks_)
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

ViewerResult WindowViewer::run() {
  ViewerResult result;
  result.windowed = true;
  std::optional<render::Rgba8Image> last_frame;
  double last_s = glfwGetTime();
  tour_start_s_ = last_s;
  while (!quit_) {
    glfwPollEvents();
    if (glfwWindowShouldClose(window_.get()) != 0) {
      if (!o_.kiosk) break;
      glfwSetWindowShouldClose(window_.get(), GLFW_FALSE);  // a kiosk quits on Ctrl+Q only
    }
    // New frames become projectors before this frame is drawn.
    if (source_ != nullptr) {
      const std::vector<scene::PosedFrame> fresh = source_->poll();
      if (!fresh.empty()) {
        feed_->ingest(fresh);
        spdlog::debug("viewer: {} new frames", fresh.size());
      }
    }
    const double now_s = glfwGetTime();
    refresh_tracks(now_s);
    const double dt_s = std::clamp(now_s - last_s, 0.0, 0.25);
    last_s = now_s;
    int fb_w = 0, fb_h = 0;
    glfwGetFramebufferSize(window_.get(), &fb_w, &fb_h);

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    handle_keys(ImGui::GetIO().WantCaptureKeyboard, fb_w, fb_h);
    handle_mouse_and_fly(dt_s);
    update_tour(now_s, fb_w, fb_h);
    playback_.tick(feed_->timeline(), static_cast<std::int64_t>(std::llround(dt_s * 1e9)));
    if (show_ui_) panels();
    if (fb_w > 0 && fb_h > 0) {
      render::DrawOptions draw = draw_;
      draw.at_time_ns = playback_.at_time_ns(feed_->timeline());
      update_track_overlay(draw.at_time_ns);
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      glViewport(0, 0, fb_w, fb_h);
      const render::ViewCamera view = camera_.view_camera(fb_w, fb_h);
      renderer_->draw(view, draw, fb_w, fb_h);
      draw_overlay(fb_w, fb_h);
      draw_time_labels(view);
    }
    ImGui::Render();
    if (fb_w > 0 && fb_h > 0) {
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      glViewport(0, 0, fb_w, fb_h);
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    }
    const bool last = o_.max_frames && result.displayed_frames + 1 >= *o_.max_frames;
    // Without --frames the last frame is not known in advance: keep each one while a screenshot
    // is wanted (only then is the read-back paid for).
    if (o_.screenshot && fb_w > 0 && fb_h > 0 && (last || !o_.max_frames)) last_frame = read_back_buffer(fb_w, fb_h);
    glfwSwapBuffers(window_.get());
    ++result.displayed_frames;
    if (last) break;
  }
  result.projectors = feed_->projector_count();
  if (o_.screenshot) {
    if (!last_frame) throw OutputError(o_.screenshot->string(), "no frame was displayed");
    render::write_png(*o_.screenshot, *last_frame);
    spdlog::info("viewer: wrote screenshot {} ({}x{})", o_.screenshot->string(), last_frame->width_px, last_frame->height_px);
    result.screenshot = o_.screenshot;
  }
  spdlog::info("viewer: {} frames displayed", result.displayed_frames);
  return result;
}

} // namespace window_detail

ViewerResult run_window(const ViewerOptions& options, const world::WorldModel& world, scene::FrameSource* source) {
  const window_detail::GlfwLibrary glfw;
  window_detail::WindowViewer viewer(options, world, source);
  return viewer.run();
}

} // namespace ave::viewer
