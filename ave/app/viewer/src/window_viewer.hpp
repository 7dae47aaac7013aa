#pragma once
// WindowViewer: the windowed viewer's state and its frame loop, declared here so that its member
// functions can live in one file per concern:
//   window.cpp           window creation, the viewer's start and end (renderer, feed, baked
//                        textures, tracks), the frame loop, run_window
//   window_input.cpp     the GLFW key and scroll callbacks, keys, mouse and fly controls
//   window_camera.cpp    fit, jump to a frame, step through the frames at the cursor, the tour
//   window_overlays.cpp  the photo overlay, the track lines and markers, their time labels
//   panels/*.cpp         the ImGui panels, one file each, and the window that holds them
// Ownership: a WindowViewer owns its window, ImGui session, renderer, projector feed and every GL
// object (the destructor releases the GL ones while the context still exists); it holds
// references to the world and the frame source (may be null), which outlive it. Not thread-safe;
// every member function (GLFW, ImGui and GL calls): the window's thread, the one calling
// run_window.
#include "projector_feed.hpp"
#include "window.hpp"
#include "window_raii.hpp"

#include "ave/app/render/scene_renderer.hpp"
#include "ave/app/scene/track_overlay.hpp"
#include "ave/app/viewer/camera_controller.hpp"
#include "ave/app/viewer/manual_alignment.hpp"
#include "ave/app/viewer/playback.hpp"
#include "ave/app/viewer/tour.hpp"
#include "ave/app/viewer/track_drawing.hpp"

#include <fmt/format.h>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ave::app::viewer::window_detail {

// ---- input through the window user pointer -------------------------------------------------

struct KeyPress {
  int key = 0, mods = 0;
};

struct InputState {
  double scroll_y = 0;
  std::vector<KeyPress> presses;
};

// GLFW callbacks (window_input.cpp): they queue into the InputState the window user pointer names.
void on_key(GLFWwindow* window, int key, int scancode, int action, int mods);
void on_scroll(GLFWwindow* window, double x, double y);

// "+12.3 s" after `start_ns` (the timeline and frames panels).
inline std::string time_label(std::int64_t t_ns, std::int64_t start_ns) {
  return fmt::format("{:+.1f} s", static_cast<double>(t_ns - start_ns) * 1e-9);
}

class WindowViewer {
public:
  WindowViewer(const ViewerOptions& o, const world::model::WorldModel& world, app::scene::FrameSource* source);
  ~WindowViewer();
  WindowViewer(const WindowViewer&) = delete;
  WindowViewer& operator=(const WindowViewer&) = delete;

  ViewerResult run();

private:
  // window.cpp
  void load_baked();
  void open_tracks();
  void refresh_tracks(double now_s);
  void bake_and_save();
  // window_camera.cpp
  void fit(int w, int h);
  void jump_to(std::int64_t frame_id);
  void step_camera(int direction);
  void update_tour(double now_s, int fb_w, int fb_h);
  // window_input.cpp
  void handle_keys(bool ui_wants_keyboard, int fb_w, int fb_h);
  void handle_mouse_and_fly(double dt_s);
  // window_overlays.cpp
  void draw_overlay(int fb_w, int fb_h);
  void update_track_overlay(std::optional<std::int64_t> at_time_ns);
  void draw_time_labels(const app::render::ViewCamera& camera);
  // panels/
  void panels();
  void panel_view();
  void panel_timeline();
  void panel_frames();
  void panel_alignment();
  void apply_edit();
  void panel_tracks();

  ViewerOptions o_;
  const world::model::WorldModel& world_;
  app::scene::FrameSource* source_;
  InputState input_;
  WindowPtr window_;
  std::optional<ImGuiSession> imgui_;
  std::optional<app::render::SceneRenderer> renderer_;
  std::optional<ProjectorFeed> feed_;
  Eigen::AlignedBox3d bounds_;
  CameraController camera_;
  Playback playback_;
  app::render::DrawOptions draw_;
  app::render::BlendOptions blend_;
  bool show_ui_ = true;
  bool quit_ = false;
  double fly_speed_mps_ = 20.0;
  double last_x_ = 0, last_y_ = 0;
  bool have_last_cursor_ = false;
  // Tour
  bool tour_active_ = false;
  double tour_start_s_ = 0;
  std::optional<Tour> tour_;
  std::size_t tour_frames_ = 0;
  double tour_aspect_ = 0;
  // Photo overlay
  std::optional<std::int64_t> overlay_frame_;
  std::optional<std::int64_t> overlay_texture_frame_;
  GlTexture overlay_texture_;
  float photo_alpha_ = 0.5f;
  // Selection and manual alignment
  std::optional<std::int64_t> selected_;
  std::optional<ManualAlignment> alignment_;
  std::string status_;
  // Tracks
  std::optional<app::scene::StoreTrackSource> track_source_;
  app::scene::TrackOverlay tracks_;
  TrackControls track_controls_;
  TrackStyle track_style_;
  std::vector<app::scene::ShownTrack> shown_tracks_;  // this frame's, into tracks_
  double next_tracks_s_ = 0;
};

} // namespace ave::app::viewer::window_detail
