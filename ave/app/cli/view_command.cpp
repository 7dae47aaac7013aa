// `ave view`: see view_command.hpp.
#include "view_command.hpp"

#include "commands.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/token_file.hpp"
#include "ave/app/render/gl_context.hpp"
#include "ave/app/scene/live_source.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ave/app/viewer/viewer.hpp"
#include "ave/world/files/world_cache.hpp"

#include <spdlog/spdlog.h>

#include <cstdio>
#include <memory>
#include <set>
#include <vector>
#include <charconv>
#include <string>


namespace ave::app::cli {
namespace {

struct ViewArgs {
  ave::app::viewer::ViewerOptions options;
  std::string world, db, snapshot_dir, screenshot, size, snapshot_size, live, token_file;
  long long frames = 0;
  bool print_options = false;
  std::vector<std::string> classes;
  bool no_tracks = false;
};

std::pair<int, int> parse_size(const std::string& text, const std::string& option) {
  // Parsed by hand: std::regex trips GCC 12's -Wmaybe-uninitialized inside libstdc++ at -O2.
  const auto bad = [&] { return base::core::InputError(option, "expected WIDTHxHEIGHT, e.g. 1280x720, got '" + text + "'"); };
  const auto x = text.find('x');
  if (x == std::string::npos || x == 0 || x + 1 >= text.size() || x > 5 || text.size() - x - 1 > 5) throw bad();
  int w = 0, h = 0;
  const char* end = text.data() + text.size();
  const auto rw = std::from_chars(text.data(), text.data() + x, w);
  const auto rh = std::from_chars(text.data() + x + 1, end, h);
  if (rw.ec != std::errc() || rw.ptr != text.data() + x || rh.ec != std::errc() || rh.ptr != end) throw bad();
  return {w, h};
}

void run_view(ViewArgs& a) {
  app::viewer::ViewerOptions& o = a.options;
  o.world_file = a.world;
  if (!a.db.empty()) o.database = a.db;
  if (!a.snapshot_dir.empty()) o.snapshot_dir = a.snapshot_dir;
  if (!a.screenshot.empty()) o.screenshot = a.screenshot;
  if (a.frames != 0) o.max_frames = a.frames;
  if (!a.size.empty()) std::tie(o.window_width_px, o.window_height_px) = parse_size(a.size, "--size");
  if (!a.snapshot_size.empty())
    std::tie(o.snapshot_width_px, o.snapshot_height_px) = parse_size(a.snapshot_size, "--snapshot-size");
  if (!a.token_file.empty() && a.live.empty()) throw base::core::InputError("--token-file", "only with --live");
  if (!a.classes.empty()) o.track_classes = std::set<std::string>(a.classes.begin(), a.classes.end());
  o.tracks = !a.no_tracks;
  if (a.print_options) {
    std::fputs(o.resolved().to_string().c_str(), stdout);
    if (!a.live.empty()) std::printf("live = %s\n", a.live.c_str());
    return;
  }
  try {
    app::viewer::ViewerResult r;
    if (a.live.empty()) {
      r = app::viewer::run_viewer(o);
    } else {
      // The daemon's stream; with --db the store's frames come first (they are also where
      // manual poses are saved). Frames of a stream in another world are refused.
      const world::model::WorldModel world = world::files::read_world_cache(o.world_file);
      app::scene::LiveSourceOptions lo;
      lo.endpoint = a.live;
      if (!a.token_file.empty()) lo.token = ave::base::core::read_token_file(a.token_file, 1);
      lo.world = world.anchor;
      std::vector<std::unique_ptr<app::scene::FrameSource>> sources;
      if (o.database) sources.push_back(std::make_unique<app::scene::StoreFrameSource>(*o.database, world));
      sources.push_back(std::make_unique<app::scene::LiveFrameSource>(lo));
      app::scene::ChainedFrameSource source(std::move(sources));
      r = app::viewer::run_viewer(o, source);
    }
    if (!r.windowed)
      for (const auto& f : r.snapshots.files) std::printf("%s\n", f.string().c_str());
  } catch (const app::render::RenderError& e) {
    spdlog::error("OpenGL: {}", e.what());
    throw CommandExit{base::core::ExitCode::failure};
  }
}

} // namespace

void register_view_command(CLI::App& app) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* view = app.add_subcommand("view", "Interactive 3D viewer of a world and the store's posed photos");
  view->add_option("--world", args->world, "world cache (.aveworld) from `ave world build`")->required();
  view->add_option("--db", args->db, "AVE store: its posed frames are projected (manual poses are saved here)");
  view->add_option("--live", args->live,
                   "the daemon's published stream: its socket path (unix:PATH) or HOST:PORT; frames are shown as they arrive");
  view->add_option("--token-file", args->token_file, "with --live over TCP: a file holding the daemon's token");
  view->add_option("--world-name", args->options.world_name, "the store's world record (default: the world file's stem)");
  view->add_flag("--fullscreen", args->options.fullscreen, "fullscreen on --monitor");
  view->add_option("--monitor", args->options.monitor, "monitor index for --fullscreen (0-based)");
  view->add_flag("--span", args->options.span, "one borderless window spanning all monitors");
  view->add_flag("--no-ui", args->options.no_ui, "no panels (wall display)");
  view->add_flag("--tour", args->options.tour, "unattended tour: camera viewpoints and an orbit of the area");
  view->add_flag("--kiosk", args->options.kiosk, "fullscreen, no UI, tour, hidden cursor; only Ctrl+Q quits");
  view->add_option("--snapshot-dir", args->snapshot_dir, "render PNG snapshots offscreen into DIR (no window)");
  view->add_option("--frames", args->frames, "quit after N displayed frames (tests)")->check(CLI::PositiveNumber);
  view->add_option("--screenshot", args->screenshot, "write the last displayed frame to FILE.png");
  view->add_option("--size", args->size, "window size WIDTHxHEIGHT (default 1280x720)");
  view->add_option("--snapshot-size", args->snapshot_size, "snapshot size WIDTHxHEIGHT (default 1280x720)");
  view->add_option("--projector-size", args->options.projector_max_side_px, "photos are downsampled to this longer side (px)");
  view->add_flag("--vsync,!--no-vsync", args->options.vsync, "wait for the display's refresh (default; --no-vsync: draw as fast as possible)");
  view->add_flag("--no-tracks", args->no_tracks, "do not draw the store's tracks");
  view->add_option("--classes", args->classes,
                   "tracks: show only these classes at first, e.g. person,car (the Tracks panel shows the others)")
      ->delimiter(',');
  view->add_option("--track-session", args->options.track_session, "tracks: only this store session's");
  view->add_flag("--print-options", args->print_options, "print the resolved options and exit");
  view->callback([args] { run_view(*args); });
}

} // namespace ave::app::cli
