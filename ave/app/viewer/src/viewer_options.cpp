// ViewerOptions; see viewer.hpp.
#include "ave/app/viewer/viewer.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>

namespace ave::app::viewer {

ViewerOptions ViewerOptions::resolved() const {
  ViewerOptions o = *this;
  if (o.kiosk) {
    o.fullscreen = !o.span;  // a kiosk on a wall of monitors spans them; otherwise fullscreen on one
    o.no_ui = true;
    o.tour = true;
  }
  if (o.world_file.empty()) throw base::core::InputError("--world", "a world file (.aveworld) is required");
  if (o.monitor < 0) throw base::core::InputError("--monitor", fmt::format("must be >= 0, got {}", o.monitor));
  if (o.fullscreen && o.span && !o.kiosk) throw base::core::InputError("--span", "use either --fullscreen or --span, not both");
  if (o.max_frames && *o.max_frames <= 0) throw base::core::InputError("--frames", fmt::format("must be > 0, got {}", *o.max_frames));
  if (o.window_width_px <= 0 || o.window_height_px <= 0)
    throw base::core::InputError("--size", fmt::format("window size must be > 0, got {}x{}", o.window_width_px, o.window_height_px));
  if (o.snapshot_width_px <= 0 || o.snapshot_height_px <= 0)
    throw base::core::InputError("--snapshot-size", fmt::format("must be > 0, got {}x{}", o.snapshot_width_px, o.snapshot_height_px));
  if (o.projector_max_side_px < 16)
    throw base::core::InputError("--projector-size", fmt::format("must be >= 16, got {}", o.projector_max_side_px));
  if (o.screenshot && o.screenshot->extension() != ".png")
    throw base::core::InputError(o.screenshot->string(), "a screenshot is written as PNG: give a .png file name");
  if (!(o.tracks_refresh_s > 0) || !std::isfinite(o.tracks_refresh_s))
    throw base::core::InputError("tracks_refresh_s", fmt::format("must be > 0, got {}", o.tracks_refresh_s));
  if (o.track_classes) {
    std::set<std::string> classes;
    for (const std::string& c : *o.track_classes) {
      // The same rule as the tracks' own classes, so "Car" names the class of "car 3".
      if (c.find_first_not_of(" \t") == std::string::npos) throw base::core::InputError("--classes", "an empty class name");
      classes.insert(app::scene::track_class(c));
    }
    o.track_classes = std::move(classes);
  }
  if (o.world_name.empty()) o.world_name = o.world_file.stem().string();
  return o;
}

std::string ViewerOptions::to_string() const {
  const auto opt_path = [](const std::optional<std::filesystem::path>& p) { return p ? p->string() : std::string("-"); };
  return fmt::format(
      "world_file = {}\ndatabase = {}\nworld_name = {}\nfullscreen = {}\nmonitor = {}\nspan = {}\nno_ui = {}\n"
      "tour = {}\nkiosk = {}\nsnapshot_dir = {}\nmax_frames = {}\nscreenshot = {}\nwindow = {}x{}\n"
      "snapshot = {}x{}\nprojector_max_side_px = {}\nvsync = {}\ntracks = {}\ntrack_classes = {}\n"
      "track_session = {}\ntracks_refresh_s = {}\n",
      world_file.string(), opt_path(database), world_name, fullscreen, monitor, span, no_ui, tour, kiosk,
      opt_path(snapshot_dir), max_frames ? std::to_string(*max_frames) : std::string("-"), opt_path(screenshot),
      window_width_px, window_height_px, snapshot_width_px, snapshot_height_px, projector_max_side_px, vsync, tracks,
      track_classes ? fmt::format("{}", fmt::join(*track_classes, ",")) : std::string("-"),
      track_session ? std::to_string(*track_session) : std::string("-"), tracks_refresh_s);
}

} // namespace ave::app::viewer
