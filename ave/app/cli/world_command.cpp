// `ave world build` and `ave world fetch-overpass`.
#include "commands.hpp"

#include "ave/base/core/atomic_file.hpp"
#include "ave/base/core/error.hpp"
#include "ave/base/core/json_text.hpp"
#include "ave/world/files/gltf_export.hpp"
#include "ave/world/osm/osm_reader.hpp"
#include "ave/world/build/world_builder.hpp"
#include "ave/world/files/world_cache.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

namespace ave::app::cli {
namespace {

struct WorldBuildArgs {
  std::string osm;
  std::string dem;
  std::string bbox;
  std::string out;
  std::string stats;
  std::string cache;
  double terrain_spacing_m = 10.0;
};

void run_world_build(const WorldBuildArgs& args) {
  world::build::WorldBuildOptions options;
  options.osm_file = args.osm;
  if (!args.dem.empty()) options.dem_file = args.dem;
  if (!args.bbox.empty()) {
    try {
      options.bbox = world::build::parse_bbox(args.bbox);
    } catch (const std::invalid_argument& e) {
      throw base::core::InputError("--bbox", e.what());
    }
  }
  options.terrain_spacing_m = args.terrain_spacing_m;

  auto progress = [](std::string_view stage, std::size_t done, std::size_t total) {
    spdlog::info("{}: {}/{} ({:.0f}%)", stage, done, total, total ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 100.0);
  };
  world::build::WorldBuildResult built = world::build::build_world(options, progress);

  const auto t_export = std::chrono::steady_clock::now();
  const world::files::GlbWriteStats glb = world::files::write_glb(built.world, args.out);
  if (!args.cache.empty()) world::files::write_world_cache(built.world, args.cache);
  built.stats.add_stage("export", std::chrono::duration<double>(std::chrono::steady_clock::now() - t_export).count());
  spdlog::info("{}: wrote {} nodes, {} triangles, {} bytes", args.out, glb.nodes, glb.triangles, glb.bytes);

  nlohmann::json stats = built.stats.to_json();
  stats["osm"] = args.osm;
  stats["dem"] = args.dem.empty() ? nlohmann::json(nullptr) : nlohmann::json(args.dem);
  stats["out"] = args.out;
  stats["glb_bytes"] = glb.bytes;
  if (!args.stats.empty()) base::core::write_file_atomically(args.stats, base::core::json_text(stats, 2) + "\n");
}

} // namespace

CLI::App& register_world_commands(CLI::App& app) {
  CLI::App* world_cmd = app.add_subcommand("world", "Build and inspect the 3D world model");
  world_cmd->require_subcommand(1);

  auto args = std::make_shared<WorldBuildArgs>();
  CLI::App* build = world_cmd->add_subcommand("build", "Build buildings (OSM) and terrain (DEM) into binary glTF");
  build->add_option("--osm", args->osm, "OpenStreetMap input: .osm.pbf, .osm (XML) or a saved Overpass API .json")
      ->required();
  build->add_option("--dem", args->dem, "Terrain model GDAL can read (SRTM .hgt, GeoTIFF, ASCII grid); without it the ground is z = 0");
  build->add_option("--bbox", args->bbox, "Area to build, W,S,E,N in degrees (WGS84)");
  build->add_option("--out", args->out, "Binary glTF 2.0 output (.glb), written atomically")->required();
  build->add_option("--stats", args->stats, "Write build statistics as JSON (counts, skips by reason, timings per stage)");
  build->add_option("--cache", args->cache, "Also write the viewer's compact world cache (.aveworld)");
  build->add_option("--terrain-spacing", args->terrain_spacing_m, "Terrain resampling in metres")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  build->callback([args] { run_world_build(*args); });

  auto overpass = std::make_shared<std::tuple<std::string, std::string, std::string, double>>(
      "", "", "https://overpass-api.de/api/interpreter", 120.0);
  CLI::App* fetch = world_cmd->add_subcommand(
      "fetch-overpass", "Query the Overpass API for buildings in a bbox and save the JSON response (needs network)");
  fetch->add_option("--bbox", std::get<0>(*overpass), "W,S,E,N in degrees")->required();
  fetch->add_option("--out", std::get<1>(*overpass), "Where to save the response (.json), to build from later")->required();
  fetch->add_option("--endpoint", std::get<2>(*overpass), "Overpass interpreter URL")->capture_default_str();
  fetch->add_option("--timeout", std::get<3>(*overpass), "Seconds")->capture_default_str();
  fetch->callback([overpass] {
    world::osm::GeoBounds bbox;
    try {
      bbox = world::build::parse_bbox(std::get<0>(*overpass));
    } catch (const std::invalid_argument& e) {
      throw base::core::InputError("--bbox", e.what());
    }
    const std::string body =
        world::osm::fetch_overpass(std::get<2>(*overpass), world::osm::overpass_query_for_buildings(bbox), std::get<3>(*overpass));
    base::core::write_file_atomically(std::get<1>(*overpass), body);
    spdlog::info("{}: saved {} bytes from {}", std::get<1>(*overpass), body.size(), std::get<2>(*overpass));
  });
  return *world_cmd;
}

} // namespace ave::app::cli
