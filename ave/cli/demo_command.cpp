// `ave demo`: the main job on its default input, and `ave world synth`.
#include "commands.hpp"

#include "ave/core/atomic_file.hpp"
#include "ave/core/json_text.hpp"
#include "ave/core/shared_data.hpp"
#include "ave/ingest/synthetic_session.hpp"
#include "ave/render/gl_context.hpp"
#include "ave/render/scene_renderer.hpp"
#include "ave/store/store.hpp"
#include "ave/viewer/viewer.hpp"
#include "ave/world/gltf_export.hpp"
#include "ave/world/synth_town.hpp"
#include "ave/world/world_builder.hpp"
#include "ave/world/world_cache.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

namespace ave::cli {
namespace {

namespace fs = std::filesystem;

fs::path executable_path() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::current_path() : p;
}

struct DemoOptions {
  std::string out_dir = "build/demo";
  bool headless = false;           // snapshots even when a display is available
  std::int64_t max_frames = 0;     // windowed: quit after this many displayed frames (0: until closed)
  double session_s = 45.0;         // length of the simulated phone session
};

// The demo's store is its own output: made anew on every run so the session is the same each time.
void remove_store(const fs::path& db) {
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(fs::path(db.string() + suffix), ec);
  fs::remove_all(fs::path(db.string() + ".images"), ec);
}

void run_demo(const DemoOptions& demo) {
  const fs::path out_dir = demo.out_dir;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw OutputError(out_dir.string(), ec.message());

  world::WorldBuildOptions options;
  const auto shared = find_shared_dir(executable_path().parent_path());
  const fs::path monaco = shared ? *shared / "data/geo/monaco-latest.osm.pbf" : fs::path();
  const fs::path srtm = shared ? *shared / "data/geo/N43E007.hgt" : fs::path();
  if (shared && fs::exists(monaco) && fs::exists(srtm)) {
    spdlog::info("demo: Monaco from {} with terrain {}", monaco.string(), srtm.string());
    options.osm_file = monaco;
    options.dem_file = srtm;
  } else {
    spdlog::info("demo: ../shared not found; building AVE's synthetic town instead");
    const world::SynthTownManifest town = world::write_synth_town(out_dir / "synth");
    options.osm_file = town.osm_file;
    options.dem_file = town.dem_file;
  }
  auto progress = [](std::string_view stage, std::size_t done, std::size_t total) {
    spdlog::info("{}: {}/{}", stage, done, total);
  };
  world::WorldBuildResult built = world::build_world(options, progress);
  const auto t_export = std::chrono::steady_clock::now();
  const world::GlbWriteStats glb = world::write_glb(built.world, out_dir / "world.glb");
  world::write_world_cache(built.world, out_dir / "world.aveworld");
  built.stats.add_stage("export", std::chrono::duration<double>(std::chrono::steady_clock::now() - t_export).count());
  const fs::path stats_path = out_dir / "world-stats.json";
  write_file_atomically(stats_path, json_text(built.stats.to_json(), 2) + "\n");
  std::printf("AVE demo: %zu buildings (%zu parts), %zu triangles, %zu bytes of glTF\n", built.stats.buildings,
              built.stats.building_parts, built.stats.triangles, glb.bytes);
  std::printf("  world:  %s\n  cache:  %s\n  stats:  %s\n", (out_dir / "world.glb").c_str(), (out_dir / "world.aveworld").c_str(),
              stats_path.c_str());

  // A simulated phone standing in a street of the world, posed by the fusion pipeline, its photos
  // rendered by the synthetic camera: the session the viewer then shows.
  const fs::path db = out_dir / "demo.db";
  remove_store(db);
  {
    auto context = render::OffscreenContext::create();
    spdlog::info("demo: rendering the synthetic camera with {} ({})", context.renderer(), context.platform());
    render::SceneRenderer facades(built.world);
    auto store = store::Store::open(db);
    ingest::SyntheticSessionOptions session;
    session.duration_s = demo.session_s;
    session.world_name = "demo";
    const auto result = ingest::write_synthetic_session(store, built.world, facades, session);
    std::printf("  store:  %s (%zu posed photos; pose error RMS %.2f m, %.2f deg against the simulator's truth)\n", db.c_str(),
                result.photos, result.rms_position_error_m, result.rms_rotation_error_deg);
  }

  viewer::ViewerOptions view;
  view.world_file = out_dir / "world.aveworld";
  view.database = db;
  view.world_name = "demo";
  if (demo.max_frames > 0) view.max_frames = demo.max_frames;
  if (demo.headless || !viewer::display_available()) view.snapshot_dir = out_dir / "snapshots";
  const auto shown = viewer::run_viewer(view);
  if (shown.windowed) {
    std::printf("  viewer: %lld frames displayed, %zu projectors\n", static_cast<long long>(shown.displayed_frames), shown.projectors);
  } else {
    std::printf("  no display: %zu snapshots in %s (renderer %s)\n", shown.snapshots.files.size(),
                (out_dir / "snapshots").c_str(), shown.snapshots.renderer.c_str());
  }
}

} // namespace

void register_demo_commands(CLI::App& app, CLI::App& world_cmd) {
  auto demo_options = std::make_shared<DemoOptions>();
  CLI::App* demo = app.add_subcommand(
      "demo", "Run the main job on its default input: the world (Monaco from ../shared, else a synthetic town), a simulated "
              "phone session posed by the fusion pipeline, shown in the viewer (headless snapshots without a display)");
  demo->add_option("--out-dir", demo_options->out_dir, "Where the outputs go")->capture_default_str();
  demo->add_flag("--headless", demo_options->headless, "Write snapshots even when a display is available");
  demo->add_option("--frames", demo_options->max_frames, "Quit the viewer after this many displayed frames")->check(CLI::PositiveNumber);
  demo->add_option("--session-s", demo_options->session_s, "Length of the simulated session, seconds")
      ->check(CLI::Range(20.0, 600.0))
      ->capture_default_str();
  demo->callback([demo_options] { run_demo(*demo_options); });

  auto synth_dir = std::make_shared<std::string>();
  auto seed = std::make_shared<unsigned>(1);
  CLI::App* synth = world_cmd.add_subcommand("synth", "Write AVE's synthetic town: town.osm and town_dem.tif");
  synth->add_option("--out-dir", *synth_dir, "Directory to write into")->required();
  synth->add_option("--seed", *seed, "Same seed, same town")->capture_default_str();
  synth->callback([synth_dir, seed] {
    world::SynthTownOptions o;
    o.seed = *seed;
    const world::SynthTownManifest town = world::write_synth_town(*synth_dir, o);
    std::printf("%s\n%s\n", town.osm_file.c_str(), town.dem_file.c_str());
  });
}

} // namespace ave::cli
