// `ave demo`: the main job on its default input, and `ave world synth`.
#include "commands.hpp"

#include "ave/core/atomic_file.hpp"
#include "ave/core/json_text.hpp"
#include "ave/core/shared_data.hpp"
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

void run_demo(const fs::path& out_dir) {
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
  std::printf("  The live viewer arrives with the viewer issue; open world.glb in Blender or three.js meanwhile.\n");
}

} // namespace

void register_demo_commands(CLI::App& app, CLI::App& world_cmd) {
  auto demo_dir = std::make_shared<std::string>("build/demo");
  CLI::App* demo = app.add_subcommand("demo", "Run the main job on its default input (Monaco from ../shared, else a synthetic town)");
  demo->add_option("--out-dir", *demo_dir, "Where the outputs go")->capture_default_str();
  demo->callback([demo_dir] { run_demo(*demo_dir); });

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
