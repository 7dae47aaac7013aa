// The windowed viewer: GLFW window with an OpenGL 3.3 core context (libepoxy resolves GL),
// SceneRenderer drawing into the default framebuffer, Dear ImGui panels on top. Every GLFW,
// ImGui and GL resource is owned by an RAII object (window_raii.hpp); GLFW callbacks reach their
// state through the window user pointer, never through globals. This file makes the window,
// starts and ends the viewer and runs its frame loop; the other concerns of WindowViewer are in
// the files window_viewer.hpp lists.
#include "window_viewer.hpp"

#include "ave/base/core/error.hpp"
#include "ave/app/projection/baked_store.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"
#include "ave/app/viewer/key_bindings.hpp"
#include "ave/app/viewer/wall_layout.hpp"

#include <algorithm>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ave::app::viewer {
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

app::render::Rgba8Image read_back_buffer(int w, int h) {
  app::render::Rgba8Image image(w, h);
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

WindowViewer::WindowViewer(const ViewerOptions& o, const world::model::WorldModel& world, app::scene::FrameSource* source)
    : o_(o), world_(world), source_(source), window_(create_window(o)) {
  glfwMakeContextCurrent(window_.get());
  glfwSwapInterval(o.vsync ? 1 : 0);
  glfwSetWindowUserPointer(window_.get(), &input_);
  glfwSetKeyCallback(window_.get(), on_key);
  glfwSetScrollCallback(window_.get(), on_scroll);
  if (o.kiosk) glfwSetInputMode(window_.get(), GLFW_CURSOR, GLFW_CURSOR_HIDDEN);
  imgui_.emplace(window_.get());
  app::render::RendererOptions ropts;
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
    const ingest::store::Store db = ingest::store::Store::open(*o_.database, {ingest::store::OpenMode::read_only});
    app::projection::load_baked_surfaces(db, world_, *renderer_);
  } catch (const base::core::InputError& e) {
    spdlog::warn("viewer: baked textures not loaded: {}", e.what());
  }
}

// The store's tracks, re-read every tracks_refresh_s (a tracker may be writing them).
void WindowViewer::open_tracks() {
  if (!o_.database || !o_.tracks) return;
  try {
    app::scene::TrackLoadOptions to;
    to.session_id = o_.track_session;
    track_source_.emplace(*o_.database, world_, to);
    refresh_tracks(glfwGetTime());
  } catch (const base::core::InputError& e) {
    spdlog::warn("viewer: tracks not loaded: {}", e.what());
  }
}

void WindowViewer::refresh_tracks(double now_s) {
  if (!track_source_ || now_s < next_tracks_s_) return;
  next_tracks_s_ = now_s + o_.tracks_refresh_s;
  try {
    app::scene::TrackOverlay fresh = track_source_->load();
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
    ingest::store::Store db = ingest::store::Store::open(*o_.database, {ingest::store::OpenMode::read_write});
    const std::int64_t world_id = ingest::store::ensure_world_record(db, world_.anchor, o_.world_name);
    const std::size_t saved = app::projection::save_baked_surfaces(db, world_id, *renderer_);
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

ViewerResult WindowViewer::run() {
  ViewerResult result;
  result.windowed = true;
  std::optional<app::render::Rgba8Image> last_frame;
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
      const std::vector<app::scene::PosedFrame> fresh = source_->poll();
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
      app::render::DrawOptions draw = draw_;
      draw.at_time_ns = playback_.at_time_ns(feed_->timeline());
      update_track_overlay(draw.at_time_ns);
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      glViewport(0, 0, fb_w, fb_h);
      const app::render::ViewCamera view = camera_.view_camera(fb_w, fb_h);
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
    if (!last_frame) throw base::core::OutputError(o_.screenshot->string(), "no frame was displayed");
    app::render::write_png(*o_.screenshot, *last_frame);
    spdlog::info("viewer: wrote screenshot {} ({}x{})", o_.screenshot->string(), last_frame->width_px, last_frame->height_px);
    result.screenshot = o_.screenshot;
  }
  spdlog::info("viewer: {} frames displayed", result.displayed_frames);
  return result;
}

} // namespace window_detail

ViewerResult run_window(const ViewerOptions& options, const world::model::WorldModel& world, app::scene::FrameSource* source) {
  const window_detail::GlfwLibrary glfw;
  window_detail::WindowViewer viewer(options, world, source);
  return viewer.run();
}

} // namespace ave::app::viewer
