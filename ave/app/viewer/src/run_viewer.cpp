// run_viewer: window when a display is there, headless snapshots otherwise; see viewer.hpp.
#include "ave/base/core/error.hpp"
#include "ave/app/render/gl_context.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ave/app/scene/track_overlay.hpp"
#include "ave/app/viewer/viewer.hpp"
#include "ave/world/files/world_cache.hpp"
#include "window.hpp"

#include <spdlog/spdlog.h>

#include <memory>

namespace ave::app::viewer {
namespace {

ViewerResult run_headless(const ViewerOptions& o, const world::model::WorldModel& world, app::scene::FrameSource* source,
                          const std::string& why) {
  if (!o.snapshot_dir)
    throw base::core::InputError("DISPLAY", why + "; give --snapshot-dir DIR to render snapshots offscreen instead");
  spdlog::info("viewer: {}: writing snapshots to {}", why, o.snapshot_dir->string());
  // One poll gives everything the source has now: the store's frames in time order.
  const std::vector<app::scene::PosedFrame> frames = source != nullptr ? source->poll() : std::vector<app::scene::PosedFrame>{};
  SnapshotOptions so;
  so.width_px = o.snapshot_width_px;
  so.height_px = o.snapshot_height_px;
  so.projector_max_side_px = o.projector_max_side_px;
  if (o.database && o.tracks) {
    try {
      app::scene::TrackLoadOptions to;
      to.session_id = o.track_session;
      so.tracks = app::scene::StoreTrackSource(*o.database, world, to).load();
      so.track_filter.classes = o.track_classes;
    } catch (const base::core::InputError& e) {
      spdlog::warn("viewer: tracks not loaded: {}", e.what());
    }
  }
  ViewerResult result;
  result.snapshots = write_snapshots(world, frames, *o.snapshot_dir, so);
  result.projectors = result.snapshots.projectors;
  spdlog::info("viewer: wrote {} snapshots ({} projectors, {} frames without a photo, {} unreadable)",
               result.snapshots.files.size(), result.snapshots.projectors, result.snapshots.frames_without_image,
               result.snapshots.unreadable_images);
  return result;
}

ViewerResult run_with(const ViewerOptions& o, const world::model::WorldModel& world, app::scene::FrameSource* source) {
  if (source != nullptr) spdlog::info("viewer: frames from {}", source->describe());
  // Snapshots are asked for explicitly, or are what is left without a display.
  if (o.snapshot_dir) return run_headless(o, world, source, "snapshots requested");
  if (!display_available()) return run_headless(o, world, source, "no display (DISPLAY and WAYLAND_DISPLAY unset)");
  try {
    return run_window(o, world, source);
  } catch (const WindowUnavailable& e) {
    return run_headless(o, world, source, std::string("no window: ") + e.what());
  }
}

} // namespace

ViewerResult run_viewer(const ViewerOptions& options) {
  const ViewerOptions o = options.resolved();
  spdlog::debug("viewer options:\n{}", o.to_string());
  const world::model::WorldModel world = world::files::read_world_cache(o.world_file);
  std::unique_ptr<app::scene::FrameSource> source;
  if (o.database) source = std::make_unique<app::scene::StoreFrameSource>(*o.database, world);
  return run_with(o, world, source.get());
}

ViewerResult run_viewer(const ViewerOptions& options, app::scene::FrameSource& source) {
  const ViewerOptions o = options.resolved();
  spdlog::debug("viewer options:\n{}", o.to_string());
  const world::model::WorldModel world = world::files::read_world_cache(o.world_file);
  return run_with(o, world, &source);
}

} // namespace ave::app::viewer
