#pragma once
// A synthetic town that AVE writes itself: OSM XML buildings (every roof shape, a courtyard
// multipolygon, a building with parts, an L-shape, a self-intersecting outline, objects that must
// be skipped) and a GeoTIFF terrain in UTM whose height is known analytically. The demo uses it
// when ../shared is absent; tests use it as a fixture whose right answers are known.
#include "ave/base/geo/world_frame.hpp"

#include <cstddef>
#include <cstdint>
#include <filesystem>

namespace ave::world::synth {

struct SynthTownOptions {
  base::geo::Geodetic anchor{43.7384, 7.4246};  // centre of the town, degrees
  int blocks_east = 6;                    // grid of single buildings, >= 1
  int blocks_north = 6;                   // >= 1
  double block_spacing_m = 34.0;          // distance between building centres, metres, >= 25
  std::uint32_t seed = 1;                 // same seed, same town, on every platform
  double dem_pixel_m = 5.0;               // GeoTIFF pixel size, metres, > 0
};

struct SynthTownManifest {
  std::filesystem::path osm_file;  // town.osm
  std::filesystem::path dem_file;  // town_dem.tif (EPSG:326zz / 327zz, float32, metres above sea level)
  std::size_t expected_buildings = 0;  // buildings a correct build produces
  std::size_t expected_parts = 0;      // building:part volumes inside them
  std::size_t expected_repaired = 0;   // outlines that need repair (self-intersecting)
  std::size_t expected_skipped = 0;    // objects that must be skipped (e.g. a way with a missing node)
  base::geo::UtmZone dem_zone;
  double dem_origin_easting_m = 0.0;   // the analytic terrain's reference point (the anchor in UTM)
  double dem_origin_northing_m = 0.0;
};

// The terrain's true height at a UTM position of the manifest's zone, metres above sea level.
double synth_terrain_height_m(const SynthTownManifest& town, double easting_m, double northing_m);

// Writes town.osm and town_dem.tif into `dir` (created if missing). Throws OutputError naming
// the file it could not write.
SynthTownManifest write_synth_town(const std::filesystem::path& dir, const SynthTownOptions& options = {});

} // namespace ave::world::synth
