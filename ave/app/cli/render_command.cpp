// `ave render`: see render_command.hpp.
#include "render_command.hpp"

#include "commands.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/geo/world_frame.hpp"
#include "ave/app/projection/baked_store.hpp"
#include "ave/app/render/gl_context.hpp"
#include "ave/app/render/scene_renderer.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ave/app/scene/track_overlay.hpp"
#include "ingest/store/store.hpp"
#include "ave/app/viewer/track_drawing.hpp"
#include "ave/world/files/world_cache.hpp"
#include "ingest/store/world_records.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <utility>
#include <cstdio>
#include <memory>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace ave::app::cli {
namespace {

struct RenderArgs {
  std::string world;
  std::string db;
  std::string camera;
  std::optional<std::int64_t> from_frame;
  std::string out;
  std::string size = "1280x720";
  std::string style = "osm";
  bool frusta = false;
  bool no_projectors = false;
  bool no_baked = false;
  bool tracks = false;
  std::vector<std::string> classes;
  std::optional<std::int64_t> track_session;
  std::optional<std::int64_t> at_ns;
};

struct BakeArgs {
  std::string world;
  std::string db;
  std::string world_name;
  std::optional<std::int64_t> at_ns;
};

[[noreturn]] void usage(const std::string& why) {
  std::fputs(fmt::format("ave render: {}\n", why).c_str(), stderr);
  throw CommandExit{base::core::ExitCode::usage};
}

std::vector<double> parse_numbers(const std::string& text, std::size_t count, const char* what) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      const double v = std::stod(item, &used);
      if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
      out.push_back(v);
    } catch (const std::exception&) {
      usage(fmt::format("{}: '{}' is not a number", what, item));
    }
  }
  if (out.size() != count) usage(fmt::format("{} needs {} comma-separated numbers, got {}", what, count, out.size()));
  return out;
}

app::render::ViewCamera camera_from_people(const world::model::WorldModel& world, const std::string& text, int w, int h) {
  const std::vector<double> v = parse_numbers(text, 7, "--camera lat,lon,alt,yaw,pitch,roll,hfov");
  if (v[0] < -90 || v[0] > 90 || v[1] < -180 || v[1] > 180) usage("--camera: latitude/longitude out of range");
  if (!(v[6] > 0 && v[6] <= 179)) usage("--camera: hfov must be in (0, 179] degrees");
  const base::geo::Geodetic anchor{world.anchor.lat_deg, world.anchor.lon_deg};
  const base::geo::WorldFrame frame(anchor, base::geo::UtmZone{world.anchor.utm_zone, world.anchor.northern_hemisphere});
  const base::geo::Geodetic at{v[0], v[1]};
  app::render::ViewCamera camera;
  camera.intrinsics = world::camera::CameraIntrinsics::from_hfov(w, h, v[6]);
  const Eigen::Vector2d xy = frame.to_local_m(at);
  camera.pose.p_W_m = Eigen::Vector3d(xy.x(), xy.y(), v[2]);
  camera.pose.q_W_C = world::camera::rotation_from_people_angles({v[3], v[4], v[5]}, frame.grid_convergence_rad(at));
  camera.near_m = 0.5;
  camera.far_m = 50000.0;
  return camera;
}

app::render::SurfaceStyle parse_style(const std::string& s) {
  if (s == "osm") return app::render::SurfaceStyle::osm_colours;
  if (s == "facades") return app::render::SurfaceStyle::procedural_facades;
  if (s == "plain") return app::render::SurfaceStyle::plain;
  usage(fmt::format("--style must be osm, facades or plain (got '{}')", s));
}

app::render::OffscreenContext make_context(const char* command) {
  try {
    return app::render::OffscreenContext::create();
  } catch (const app::render::RenderError& e) {
    std::fputs(fmt::format("ave {}: {}\n", command, e.what()).c_str(), stderr);
    throw CommandExit{base::core::ExitCode::failure};
  }
}

// Every posed frame of the store with a readable image becomes a projector. One bad image must
// not hide the rest of the store: it is reported and counted. Returns (projectors, unreadable).
std::pair<std::size_t, std::size_t> project_store_frames(const std::string& db, const world::model::WorldModel& world,
                                                         app::render::SceneRenderer& renderer,
                                                         const app::render::RendererOptions& options) {
  std::size_t projectors = 0, unreadable = 0;
  app::scene::StoreFrameSource source(db, world);
  for (app::scene::PosedFrame& f : source.poll()) {
    if (f.image_path.empty()) continue;
    app::render::Projector p;
    p.frame_id = f.frame_id;
    p.time_ns = f.time_ns;
    p.intrinsics = f.intrinsics;
    p.pose = f.pose;
    try {
      p.image = app::render::downsample_to(app::render::read_image(f.image_path), options.projector_image_max_side_px);
    } catch (const base::core::InputError& e) {
      std::fputs(fmt::format("ave: warning: frame {}: {}\n", f.frame_id, e.what()).c_str(), stderr);
      ++unreadable;
      continue;
    }
    renderer.set_projector(std::move(p));
    ++projectors;
  }
  return {projectors, unreadable};
}

void run_render(const RenderArgs& args) {
  int w = 0, h = 0;
  {
    const auto x = args.size.find('x');
    if (x == std::string::npos) usage("--size must be WxH, e.g. 1280x720");
    const std::vector<double> wh = parse_numbers(args.size.substr(0, x) + "," + args.size.substr(x + 1), 2, "--size WxH");
    if (wh[0] < 1 || wh[1] < 1 || wh[0] > 16384 || wh[1] > 16384 || wh[0] != std::floor(wh[0]) || wh[1] != std::floor(wh[1]))
      usage("--size: width and height must be whole numbers in [1, 16384]");
    w = static_cast<int>(wh[0]), h = static_cast<int>(wh[1]);
  }
  if (args.camera.empty() == !args.from_frame) usage("give exactly one of --camera and --from-frame");
  if (args.from_frame && args.db.empty()) usage("--from-frame needs --db");
  if (args.tracks && args.db.empty()) usage("--tracks needs --db");
  if ((!args.classes.empty() || args.track_session) && !args.tracks) usage("--classes and --track-session go with --tracks");
  const app::render::SurfaceStyle style = parse_style(args.style);

  const world::model::WorldModel world = world::files::read_world_cache(args.world);
  app::render::ViewCamera camera;
  std::optional<ingest::store::Store> store;
  if (!args.db.empty()) {
    ingest::store::OpenOptions options;
    options.mode = ingest::store::OpenMode::read_only;
    store.emplace(ingest::store::Store::open(args.db, options));
  }
  if (args.from_frame) {
    const std::optional<app::scene::PosedFrame> frame = app::scene::load_posed_frame(*store, world, *args.from_frame);
    if (!frame) throw base::core::InputError(args.db, fmt::format("frame {} has no pose in this world", *args.from_frame));
    const auto& k = frame->intrinsics;
    const int fh = std::max(1, static_cast<int>(std::lround(static_cast<double>(w) * k.height_px / k.width_px)));
    camera.intrinsics = k.scaled_to(w, fh);
    camera.intrinsics.k1 = camera.intrinsics.k2 = 0.0;  // the view itself is drawn as a pinhole
    camera.pose = frame->pose;
  } else {
    camera = camera_from_people(world, args.camera, w, h);
  }

  app::render::OffscreenContext context = make_context("render");
  app::render::RendererOptions options;
  app::render::SceneRenderer renderer(world, options);

  std::size_t projectors = 0, unreadable = 0, baked = 0;
  if (store && !args.no_baked) baked = app::projection::load_baked_surfaces(*store, world, renderer);
  if (store && !args.no_projectors) std::tie(projectors, unreadable) = project_store_frames(args.db, world, renderer, options);
  std::size_t tracks_shown = 0;
  if (args.tracks) {
    app::scene::TrackLoadOptions to;
    to.session_id = args.track_session;
    const app::scene::TrackOverlay overlay = app::scene::load_tracks(*store, world, to);
    app::scene::TrackFilter filter;
    if (!args.classes.empty()) {
      filter.classes.emplace();
      for (const std::string& c : args.classes) filter.classes->insert(app::scene::track_class(c));
    }
    filter.at_time_ns = args.at_ns;
    const std::vector<app::scene::ShownTrack> shown = overlay.shown(filter);
    app::viewer::TrackPrimitives prims = app::viewer::track_primitives(shown);
    tracks_shown = prims.markers.size();
    renderer.set_overlay_lines(std::move(prims.lines));
    renderer.set_overlay_markers(prims.markers_and_dots());
  }
  app::render::DrawOptions draw;
  draw.at_time_ns = args.at_ns;
  draw.style = style;
  draw.frusta = args.frusta;
  draw.projectors = !args.no_projectors;
  draw.baked_textures = !args.no_baked;
  const app::render::Rgba8Image image = renderer.render_image(camera, draw);
  app::render::write_png(args.out, image);
  std::fputs(fmt::format("wrote {} ({}x{}, {} projectors{}, {} baked surfaces{}, {})\n", args.out, image.width_px,
                         image.height_px, projectors,
                         unreadable > 0 ? fmt::format(", {} unreadable images", unreadable) : std::string(), baked,
                         args.tracks ? fmt::format(", {} tracks", tracks_shown) : std::string(), context.renderer())
                 .c_str(),
             stdout);
}

void run_bake(const BakeArgs& args) {
  const world::model::WorldModel world = world::files::read_world_cache(args.world);
  ingest::store::OpenOptions options;
  options.mode = ingest::store::OpenMode::read_write;
  ingest::store::Store store = ingest::store::Store::open(args.db, options);
  const std::string name = args.world_name.empty() ? std::filesystem::path(args.world).stem().string() : args.world_name;
  const std::int64_t world_id = ingest::store::ensure_world_record(store, world.anchor, name);
  app::render::OffscreenContext context = make_context("bake");
  app::render::RendererOptions renderer_options;
  app::render::SceneRenderer renderer(world, renderer_options);
  // What was baked before stays; this run's photos paint over it where they see the surfaces.
  app::projection::load_baked_surfaces(store, world, renderer);
  const auto [projectors, unreadable] = project_store_frames(args.db, world, renderer, renderer_options);
  renderer.bake_projectors(args.at_ns);
  const std::size_t saved = app::projection::save_baked_surfaces(store, world_id, renderer);
  std::fputs(fmt::format("baked {} projectors{} into {} surfaces of {} (world '{}')\n", projectors,
                         unreadable > 0 ? fmt::format(" ({} unreadable images skipped)", unreadable) : std::string(), saved,
                         args.db, name)
                 .c_str(),
             stdout);
}

} // namespace

void register_render_command(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand("render", "Render one image of a world (headless), with a store's photos projected");
  cmd->add_option("--world", args->world, "World cache (.aveworld) from `ave world build --cache`")->required();
  cmd->add_option("--db", args->db, "AVE store: its posed frames are projected onto the world");
  cmd->add_option("--camera", args->camera,
                  "lat,lon,alt,yaw,pitch,roll,hfov: degrees, metres above sea level, yaw clockwise from true north, "
                  "pitch up, roll clockwise, horizontal field of view");
  cmd->add_option("--from-frame", args->from_frame, "Render from this store frame's pose and intrinsics");
  cmd->add_option("--out", args->out, "PNG output, written atomically")->required();
  cmd->add_option("--size", args->size, "Image size WxH in pixels")->capture_default_str();
  cmd->add_option("--style", args->style, "Surface style: osm (lit OSM colours), facades (synthetic), plain")
      ->capture_default_str();
  cmd->add_flag("--frusta", args->frusta, "Draw each projector's frustum");
  cmd->add_flag("--no-projectors", args->no_projectors, "Do not project the store's photos");
  cmd->add_flag("--no-baked", args->no_baked, "Do not draw the store's baked textures");
  cmd->add_flag("--tracks", args->tracks, "Draw the store's tracks: a marker per object, a line through its sightings");
  cmd->add_option("--classes", args->classes, "With --tracks: only these classes, e.g. person,car")->delimiter(',');
  cmd->add_option("--track-session", args->track_session, "With --tracks: only this store session's tracks");
  cmd->add_option("--at-ns", args->at_ns,
                  "The timeline's time: only photos and track sightings at or before it (their clock: UTC ns, else host ns)");
  cmd->callback([args] { run_render(*args); });

  auto bake = std::make_shared<BakeArgs>();
  CLI::App* b = app.add_subcommand(
      "bake", "Paint the store's posed photos onto the world's surfaces (oldest first, newer over older) and save the "
              "textures with the store, so later renders and viewers show them without the photos");
  b->add_option("--world", bake->world, "World cache (.aveworld)")->required();
  b->add_option("--db", bake->db, "AVE store (opened read-write)")->required();
  b->add_option("--world-name", bake->world_name, "The store's world record (default: the world file's stem)");
  b->add_option("--at-ns", bake->at_ns, "Only photos taken at or before this time (the frames' clock, ns)");
  b->callback([bake] { run_bake(*bake); });
}

} // namespace ave::app::cli
