// Headless snapshots and the viewer's starting view; see viewer.hpp.
#include "ave/base/core/error.hpp"
#include "ave/app/render/gl_context.hpp"
#include "ave/app/render/image.hpp"
#include "ave/app/viewer/camera_controller.hpp"
#include "ave/app/viewer/viewer.hpp"
#include "projector_feed.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <system_error>

namespace ave::app::viewer {

app::render::ViewCamera initial_view(const Eigen::AlignedBox3d& bounds_W, int width_px, int height_px) {
  CameraController c;
  c.fit(bounds_W, static_cast<double>(width_px) / height_px);
  return c.view_camera(width_px, height_px);
}

bool display_available() {
  for (const char* name : {"DISPLAY", "WAYLAND_DISPLAY"}) {
    const char* v = std::getenv(name);
    if (v != nullptr && *v != '\0') return true;
  }
  return false;
}

namespace {

// The camera of one frame at `width_px` across, its photo's aspect kept.
app::render::ViewCamera frame_view(const app::scene::PosedFrame& frame, int width_px, double near_m, double far_m) {
  const int h = std::max(1, static_cast<int>(std::lround(static_cast<double>(width_px) * frame.intrinsics.height_px /
                                                          frame.intrinsics.width_px)));
  app::render::ViewCamera cam;
  cam.intrinsics = frame.intrinsics.scaled_to(width_px, h);
  cam.pose = frame.pose;
  cam.near_m = near_m;
  cam.far_m = far_m;
  return cam;
}

} // namespace

SnapshotReport write_snapshots(const world::model::WorldModel& world, std::span<const app::scene::PosedFrame> frames,
                               const std::filesystem::path& dir, const SnapshotOptions& options) {
  if (options.width_px <= 0 || options.height_px <= 0)
    throw std::invalid_argument(fmt::format("snapshot size must be > 0, got {}x{}", options.width_px, options.height_px));
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw base::core::OutputError(dir.string(), "cannot create the snapshot directory: " + ec.message());

  app::render::OffscreenContext context = app::render::OffscreenContext::create();
  SnapshotReport report;
  report.renderer = context.renderer();
  spdlog::info("snapshots: offscreen OpenGL on {} ({})", report.renderer, context.platform());

  app::render::RendererOptions ropts;
  ropts.projector_image_max_side_px = options.projector_max_side_px;
  app::render::SceneRenderer renderer(world, ropts);
  ProjectorFeed feed(renderer, options.projector_max_side_px);
  // The same path the window takes: frames in time order, as one poll.
  std::vector<app::scene::PosedFrame> sorted(frames.begin(), frames.end());
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) {
    return a.time_ns != b.time_ns ? a.time_ns < b.time_ns : a.frame_id < b.frame_id;
  });
  feed.ingest(sorted);
  report.projectors = feed.projector_count();
  report.frames_without_image = feed.frames_without_image();
  report.unreadable_images = feed.unreadable_images();
  if (!options.tracks.empty()) {
    app::scene::TrackFilter filter = options.track_filter;
    if (!filter.at_time_ns) filter.at_time_ns = options.draw.at_time_ns;
    const std::vector<app::scene::ShownTrack> shown = options.tracks.shown(filter);
    TrackPrimitives prims = track_primitives(shown, options.track_style);
    report.tracks_shown = prims.markers.size();
    renderer.set_overlay_lines(std::move(prims.lines));
    renderer.set_overlay_markers(prims.markers_and_dots());
    spdlog::info("snapshots: {} of {} tracks shown", shown.size(), options.tracks.tracks().size());
  }

  const auto write = [&](const std::string& name, const app::render::ViewCamera& cam) {
    const std::filesystem::path path = dir / name;
    const app::render::Rgba8Image image = renderer.render_image(cam, options.draw);
    app::render::write_png(path, image);
    spdlog::info("snapshot: wrote {} ({}x{})", path.string(), image.width_px, image.height_px);
    report.files.push_back(path);
  };

  Eigen::AlignedBox3d bounds = area_of_interest(world);
  if (bounds.isEmpty()) bounds = renderer.world_bounds_W();
  const app::render::ViewCamera fit = initial_view(bounds, options.width_px, options.height_px);
  write("fit.png", fit);
  std::size_t views = 0;
  for (const app::scene::PosedFrame& f : feed.timeline().frames()) {
    if (views >= options.max_camera_views) {
      spdlog::info("snapshots: {} more camera views not written (limit {})", feed.timeline().frames().size() - views,
                   options.max_camera_views);
      break;
    }
    if (f.intrinsics.width_px <= 0 || f.intrinsics.height_px <= 0) continue;
    write(fmt::format("camera_{}.png", f.frame_id), frame_view(f, options.width_px, 0.3, fit.far_m));
    ++views;
  }
  return report;
}

} // namespace ave::app::viewer
