#pragma once
// The staged `ave world build` pipeline: OSM buildings and a DEM in, a WorldModel out, with
// statistics a person or a test can check (counts, skips by reason, timings per stage).
#include "ave/base/geo/world_frame.hpp"
#include "ave/world/osm/osm_reader.hpp"
#include "ave/world/model/world_model.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ave::world::build {

struct WorldBuildOptions {
  std::filesystem::path osm_file;                 // .osm.pbf, .osm (XML) or Overpass .json
  std::optional<std::filesystem::path> dem_file;  // any raster GDAL reads; none: flat ground at z = 0
  std::optional<osm::GeoBounds> bbox;                  // keep only buildings intersecting it (degrees)
  std::optional<base::geo::Geodetic> anchor;            // origin of W; default: centre of bbox, else of the data
  double terrain_spacing_m = 10.0;                // resampling of the DEM into W, metres, > 0
  double terrain_margin_m = 100.0;                // terrain beyond the buildings' extent, metres, >= 0
  double min_footprint_area_m2 = 1.0;             // smaller (repaired) footprints are dropped
};

struct StageTiming {
  std::string stage;  // read, assemble, mesh, terrain, export
  double seconds = 0.0;
};

struct WorldBuildStats {
  std::size_t buildings = 0;        // buildings built (with at least one volume)
  std::size_t building_parts = 0;   // building:part volumes built
  std::size_t volumes = 0;          // closed volumes meshed (parts + outlines without parts)
  std::size_t repaired_footprints = 0;
  std::size_t orphan_parts = 0;     // parts inside no building, built as buildings of their own
  std::size_t open_meshes = 0;      // volumes whose mesh is not closed (should be 0)
  std::size_t triangles = 0;        // all triangles, buildings and terrain
  std::size_t building_triangles = 0;
  std::size_t terrain_triangles = 0;
  std::size_t terrain_nodata_samples = 0;
  std::map<std::string, std::size_t> skipped;  // reason -> count
  std::map<std::string, std::size_t> warnings; // tag problems etc., reason -> count
  model::WorldAnchor anchor;
  std::vector<StageTiming> stages;

  void add_stage(std::string stage, double seconds);
  nlohmann::json to_json() const;
};

struct WorldBuildResult {
  model::WorldModel world;
  WorldBuildStats stats;
};

// Reports progress of long stages: (stage, items done, items total).
using BuildProgress = std::function<void(std::string_view stage, std::size_t done, std::size_t total)>;

// Runs read, assemble, terrain and mesh. Throws InputError naming the input when the OSM file or
// DEM is unreadable, when the DEM does not cover the buildings, when the bbox is empty or
// invalid, or when nothing buildable is left: a partial world is never returned as complete.
WorldBuildResult build_world(const WorldBuildOptions& options, const BuildProgress& progress = {});

// A square area of a larger extract: the buildings intersecting a square of half size
// `half_size_m` around a centre (which becomes W's origin), on the DEM's terrain.
struct SquareAreaOptions {
  std::filesystem::path osm_file;  // OSM PBF/XML/Overpass JSON, e.g. ../shared/data/geo/monaco-latest.osm.pbf
  std::filesystem::path dem_file;  // any GDAL DEM, e.g. ../shared/data/geo/N43E007.hgt
  double centre_lat_deg = 0.0;     // [-90, 90]
  double centre_lon_deg = 0.0;     // [-180, 180]
  double half_size_m = 250.0;      // > 0
  double terrain_spacing_m = 5.0;  // > 0
};

// Builds a SquareAreaOptions area through build_world. Throws std::invalid_argument for a
// half size that is not > 0, and what build_world throws.
model::WorldModel build_square_area(const SquareAreaOptions& options);

// Parses "W,S,E,N" in degrees; throws std::invalid_argument naming what is wrong.
osm::GeoBounds parse_bbox(std::string_view text);

} // namespace ave::world::build
