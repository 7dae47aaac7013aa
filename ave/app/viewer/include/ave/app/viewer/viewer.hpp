#pragma once
// The interactive viewer (`ave view`): a GLFW window with the world lit, posed photos projected
// onto it from a FrameSource, Dear ImGui panels (projectors, timeline, manual alignment), wall
// display modes (fullscreen on a monitor, one borderless window spanning monitors, tour, kiosk),
// and, with no display, headless snapshots rendered offscreen (EGL) by the same logic.
#include "ave/app/render/scene_renderer.hpp"
#include "ave/app/scene/posed_frame.hpp"
#include "ave/app/scene/track_overlay.hpp"
#include "ave/app/viewer/track_drawing.hpp"
#include "ave/world/model/world_model.hpp"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

namespace ave::app::viewer {

// Every option of the viewer; `ave view` parses its flags into this.
struct ViewerOptions {
  std::filesystem::path world_file;         // .aveworld (required)
  std::optional<std::filesystem::path> database;  // AVE store: its posed frames become projectors
  std::string world_name;                   // the store's world record; empty: world_file's stem
  bool fullscreen = false;                  // fullscreen on `monitor`
  int monitor = 0;                          // 0-based monitor index (glfwGetMonitors order)
  bool span = false;                        // one borderless window over the union of all monitors
  bool no_ui = false;                       // no ImGui panels
  bool tour = false;                        // unattended tour of the viewpoints and an orbit
  bool kiosk = false;                       // fullscreen + no UI + tour + hidden cursor; only Ctrl+Q quits
  std::optional<std::filesystem::path> snapshot_dir;  // headless snapshots into this directory
  std::optional<std::int64_t> max_frames;   // quit after this many displayed frames (> 0), for tests
  std::optional<std::filesystem::path> screenshot;  // write the last displayed frame (PNG)
  int window_width_px = 1280, window_height_px = 720;  // windowed mode, > 0
  int snapshot_width_px = 1280, snapshot_height_px = 720;  // the fit view's snapshot size, > 0
  int projector_max_side_px = 1024;         // photos are downsampled to this when they arrive, >= 16
  bool vsync = true;
  // Tracks of the store (`database`): drawn unless `tracks` is false (--no-tracks); only these
  // classes at first (--classes; the Tracks panel can show the others); only one session's
  // (--track-session); re-read every tracks_refresh_s (> 0) while the window is open, so a
  // live store's new sightings appear.
  bool tracks = true;
  std::optional<std::set<std::string>> track_classes;
  std::optional<std::int64_t> track_session;
  double tracks_refresh_s = 1.0;

  // Kiosk implies fullscreen, no UI and tour; returns the options with that applied, checked.
  // Throws ave::base::core::InputError naming the option ("--monitor", "--frames", ...) when one is invalid.
  ViewerOptions resolved() const;
  // One "key = value" line per option, for logs and --help-like dumps.
  std::string to_string() const;
};

struct SnapshotOptions {
  int width_px = 1280, height_px = 720;  // the fit view; camera views keep their photo's aspect at this width
  int projector_max_side_px = 1024;
  app::render::DrawOptions draw;              // projectors on, frusta off by default
  std::size_t max_camera_views = 64;     // at most this many camera-view snapshots
  // Drawn over the world in every snapshot (scene::TrackFilter's at_time_ns follows
  // draw.at_time_ns when the filter has none).
  app::scene::TrackOverlay tracks;
  app::scene::TrackFilter track_filter;
  TrackStyle track_style;
};

// What write_snapshots wrote.
struct SnapshotReport {
  std::vector<std::filesystem::path> files;  // fit.png first, then camera_<frame id>.png in time order
  std::size_t projectors = 0;                // frames whose photo became a projector
  std::size_t frames_without_image = 0;      // shown as frusta only / skipped
  std::size_t unreadable_images = 0;         // read_image failed (logged, skipped)
  std::size_t tracks_shown = 0;              // tracks with a marker in the snapshots
  std::string renderer;                      // GL_RENDERER of the offscreen context
};

// Renders, with an offscreen OpenGL context of its own (render::OffscreenContext), the fit view
// of the world's buildings (fit.png, initial_view of area_of_interest) and each frame's own viewpoint with all the frames projected
// (camera_<frame_id>.png), into `dir` (created when missing). Logs each file it wrote. Frames
// whose image cannot be read are logged and counted, not fatal. Throws render::RenderError when
// no offscreen context can be made, ave::base::core::OutputError naming a file that cannot be written.
SnapshotReport write_snapshots(const world::model::WorldModel& world, std::span<const app::scene::PosedFrame> frames,
                               const std::filesystem::path& dir, const SnapshotOptions& options = {});

// The viewer's starting camera for a viewport: the whole box (the window and the snapshots use
// area_of_interest(world)) from the south-south-west, looking down 35 degrees (the same as
// CameraController::fit with its defaults and hfov 60).
app::render::ViewCamera initial_view(const Eigen::AlignedBox3d& bounds_W, int width_px, int height_px);

// Whether a display server is named in the environment (DISPLAY or WAYLAND_DISPLAY non-empty).
bool display_available();

struct ViewerResult {
  bool windowed = false;              // false: headless snapshots
  std::int64_t displayed_frames = 0;  // windowed: frames swapped to the screen
  std::size_t projectors = 0;         // projectors at the end
  std::optional<std::filesystem::path> screenshot;  // written
  SnapshotReport snapshots;           // headless mode
};

// Runs the viewer until the window is closed (or --frames is reached). With snapshot_dir, or
// when no display is available or the window cannot be created, it renders headless snapshots
// into snapshot_dir instead (write_snapshots of the store's frames) and throws
// ave::base::core::InputError("DISPLAY", ...) when none was given. Throws ave::base::core::InputError naming the world
// file or database when they cannot be read, or the option that is invalid.
ViewerResult run_viewer(const ViewerOptions& options);
// The same with frames from `source` instead of options.database (e.g. a scene::QueueFrameSource
// fed by the daemon's live stream); options.database is then only where manual poses are saved.
// The source is polled once per displayed frame, and what it returns is projected in that frame.
ViewerResult run_viewer(const ViewerOptions& options, app::scene::FrameSource& source);

} // namespace ave::app::viewer
