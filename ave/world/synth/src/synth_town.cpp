#include "ave/world/synth/synth_town.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <array>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace ave::world::synth {
namespace {


// Uniform in [lo, hi) from mt19937's raw output: std::uniform_real_distribution is not
// specified bit-for-bit, and the town must be identical on every platform.
class Uniform {
public:
  explicit Uniform(std::uint32_t seed) : engine_(seed) {}
  double operator()(double lo, double hi) {
    const double u = static_cast<double>(engine_() >> 8) * (1.0 / 16777216.0);
    return lo + (hi - lo) * u;
  }
  int pick(int n) { return static_cast<int>(engine_() % static_cast<std::uint32_t>(n)); }

private:
  std::mt19937 engine_;
};

class OsmXmlWriter {
public:
  explicit OsmXmlWriter(const base::geo::WorldFrame& frame) : frame_(frame) {}

  std::int64_t node(const Eigen::Vector2d& p_m) {
    const base::geo::Geodetic g = frame_.to_geodetic(p_m);
    const std::int64_t id = next_node_++;
    nodes_ += fmt::format("  <node id=\"{}\" version=\"1\" lat=\"{:.9f}\" lon=\"{:.9f}\"/>\n", id, g.lat_deg, g.lon_deg);
    return id;
  }

  // A closed way through `ring` (not repeated closing point); returns its id.
  std::int64_t way(const std::vector<Eigen::Vector2d>& ring, const std::vector<std::pair<std::string, std::string>>& tags) {
    std::vector<std::int64_t> ids;
    for (const auto& p : ring) ids.push_back(node(p));
    ids.push_back(ids.front());
    return way_from_nodes(ids, tags);
  }

  std::int64_t way_from_nodes(const std::vector<std::int64_t>& node_ids,
                              const std::vector<std::pair<std::string, std::string>>& tags) {
    const std::int64_t id = next_way_++;
    ways_ += fmt::format("  <way id=\"{}\" version=\"1\">\n", id);
    for (std::int64_t n : node_ids) ways_ += fmt::format("    <nd ref=\"{}\"/>\n", n);
    for (const auto& [k, v] : tags) ways_ += fmt::format("    <tag k=\"{}\" v=\"{}\"/>\n", k, v);
    ways_ += "  </way>\n";
    return id;
  }

  void multipolygon(std::int64_t outer, std::int64_t inner, const std::vector<std::pair<std::string, std::string>>& tags) {
    relations_ += fmt::format("  <relation id=\"{}\" version=\"1\">\n", next_relation_++);
    relations_ += fmt::format("    <member type=\"way\" ref=\"{}\" role=\"outer\"/>\n", outer);
    relations_ += fmt::format("    <member type=\"way\" ref=\"{}\" role=\"inner\"/>\n", inner);
    relations_ += "    <tag k=\"type\" v=\"multipolygon\"/>\n";
    for (const auto& [k, v] : tags) relations_ += fmt::format("    <tag k=\"{}\" v=\"{}\"/>\n", k, v);
    relations_ += "  </relation>\n";
  }

  std::string document() const {
    return "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\" generator=\"ave world synth\">\n" + nodes_ + ways_ +
           relations_ + "</osm>\n";
  }

private:
  const base::geo::WorldFrame& frame_;
  std::int64_t next_node_ = 1;
  std::int64_t next_way_ = 1000;
  std::int64_t next_relation_ = 5000;
  std::string nodes_, ways_, relations_;
};

std::vector<Eigen::Vector2d> rectangle(const Eigen::Vector2d& centre_m, double width_m, double depth_m, double angle_rad) {
  const Eigen::Vector2d ax(std::cos(angle_rad), std::sin(angle_rad));
  const Eigen::Vector2d ay(-ax.y(), ax.x());
  const double hw = 0.5 * width_m, hd = 0.5 * depth_m;
  return {centre_m - hw * ax - hd * ay, centre_m + hw * ax - hd * ay, centre_m + hw * ax + hd * ay, centre_m - hw * ax + hd * ay};
}

std::vector<Eigen::Vector2d> reversed(std::vector<Eigen::Vector2d> ring) {
  return {ring.rbegin(), ring.rend()};
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.flush();
  if (!out) throw base::core::OutputError(path.string(), "could not write");
}

void write_dem(const SynthTownManifest& town, const std::filesystem::path& path, double half_extent_m, double pixel_m) {
  GDALAllRegister();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (driver == nullptr) throw base::core::OutputError(path.string(), "GDAL has no GTiff driver");
  const int n = static_cast<int>(std::ceil(2.0 * half_extent_m / pixel_m));
  GDALDatasetUniquePtr ds(driver->Create(path.c_str(), n, n, 1, GDT_Float32, nullptr));
  if (!ds) throw base::core::OutputError(path.string(), CPLGetLastErrorMsg());
  const double west = town.dem_origin_easting_m - half_extent_m;
  const double north = town.dem_origin_northing_m + half_extent_m;
  std::array<double, 6> gt{west, pixel_m, 0.0, north, 0.0, -pixel_m};
  ds->SetGeoTransform(gt.data());
  OGRSpatialReference srs;
  srs.SetWellKnownGeogCS("WGS84");
  srs.SetUTM(town.dem_zone.zone, town.dem_zone.northern ? TRUE : FALSE);
  ds->SetSpatialRef(&srs);
  std::vector<float> row(static_cast<std::size_t>(n));
  GDALRasterBand* band = ds->GetRasterBand(1);
  for (int r = 0; r < n; ++r) {
    // Pixel-is-area: each value is the height at its pixel's centre.
    const double northing = north - (r + 0.5) * pixel_m;
    for (int c = 0; c < n; ++c)
      row[static_cast<std::size_t>(c)] = static_cast<float>(synth_terrain_height_m(town, west + (c + 0.5) * pixel_m, northing));
    if (band->RasterIO(GF_Write, 0, r, n, 1, row.data(), n, 1, GDT_Float32, 0, 0) != CE_None)
      throw base::core::OutputError(path.string(), CPLGetLastErrorMsg());
  }
  // GDAL 3.6 reports write errors at flush time only through its error state.
  CPLErrorReset();
  ds->FlushCache(true);
  ds.reset();
  if (CPLGetLastErrorType() >= CE_Failure) throw base::core::OutputError(path.string(), CPLGetLastErrorMsg());
}

} // namespace

double synth_terrain_height_m(const SynthTownManifest& town, double easting_m, double northing_m) {
  const double dx = easting_m - town.dem_origin_easting_m;
  const double dy = northing_m - town.dem_origin_northing_m;
  return 40.0 + 0.04 * dx + 0.02 * dy + 2.0 * std::sin(dx / 90.0) * std::cos(dy / 110.0);
}

SynthTownManifest write_synth_town(const std::filesystem::path& dir, const SynthTownOptions& options) {
  if (options.blocks_east < 1 || options.blocks_north < 1 || !(options.block_spacing_m >= 25.0) || !(options.dem_pixel_m > 0.0))
    throw std::invalid_argument("synthetic town: blocks >= 1, spacing >= 25 m and pixel > 0 m are required");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw base::core::OutputError(dir.string(), ec.message());

  const base::geo::WorldFrame frame(options.anchor);
  SynthTownManifest town;
  town.osm_file = dir / "town.osm";
  town.dem_file = dir / "town_dem.tif";
  town.dem_zone = frame.projection().zone();
  town.dem_origin_easting_m = frame.origin_easting_m();
  town.dem_origin_northing_m = frame.origin_northing_m();

  OsmXmlWriter osm(frame);
  Uniform rnd(options.seed);
  static constexpr std::array<const char*, 13> kRoofs = {"flat",   "skillion", "gabled", "hipped",  "pyramidal", "dome",   "half-hipped",
                                                          "gambrel", "mansard", "round",  "onion", "cone",      "saltbox"};
  static constexpr std::array<const char*, 5> kTypes = {"house", "apartments", "commercial", "yes", "office"};
  static constexpr std::array<const char*, 6> kColours = {"white", "#d8c8a8", "beige", "#a0522d", "lightgrey", "#b0c4de"};

  const double sx = 0.5 * (options.blocks_east - 1), sy = 0.5 * (options.blocks_north - 1);
  int k = 0;
  for (int j = 0; j < options.blocks_north; ++j) {
    for (int i = 0; i < options.blocks_east; ++i, ++k) {
      const Eigen::Vector2d c((i - sx) * options.block_spacing_m, (j - sy) * options.block_spacing_m);
      const double w = rnd(10.0, 18.0), d = rnd(8.0, 14.0), angle = rnd(0.0, std::numbers::pi / 2);
      const char* roof = kRoofs[static_cast<std::size_t>(k) % kRoofs.size()];
      std::vector<std::pair<std::string, std::string>> tags{{"building", kTypes[static_cast<std::size_t>(rnd.pick(5))]},
                                                            {"roof:shape", roof},
                                                            {"building:colour", kColours[static_cast<std::size_t>(rnd.pick(6))]}};
      if (k % 2 == 0) tags.emplace_back("building:levels", std::to_string(1 + rnd.pick(6)));
      else tags.emplace_back("height", fmt::format("{:.1f}", rnd(6.0, 24.0)));
      if (std::string(roof) != "flat") tags.emplace_back("roof:height", fmt::format("{:.1f}", rnd(2.0, 4.0)));
      if (std::string(roof) == "skillion" && k % 3 == 0) tags.emplace_back("roof:direction", "SW");
      osm.way(rectangle(c, w, d, angle), tags);
      ++town.expected_buildings;
    }
  }

  // Special cases east of the grid, each on its own lot.
  const double x0 = (sx + 1.5) * options.block_spacing_m;
  // A courtyard block: a multipolygon relation with an inner ring.
  const auto outer = osm.way(rectangle({x0, -40.0}, 40.0, 40.0, 0.0), {});
  const auto inner = osm.way(reversed(rectangle({x0, -40.0}, 16.0, 16.0, 0.0)), {});
  osm.multipolygon(outer, inner, {{"building", "apartments"}, {"building:levels", "5"}, {"roof:colour", "darkred"}});
  ++town.expected_buildings;
  // A building drawn by its parts: a base and a tower on top of it.
  osm.way(rectangle({x0, 20.0}, 20.0, 20.0, 0.0), {{"building", "yes"}, {"height", "30"}});
  osm.way(rectangle({x0, 20.0}, 20.0, 20.0, 0.0), {{"building:part", "yes"}, {"height", "10"}});
  osm.way(rectangle({x0, 20.0}, 8.0, 8.0, 0.0),
          {{"building:part", "yes"}, {"min_height", "10"}, {"height", "30"}, {"roof:shape", "pyramidal"}, {"roof:height", "6"}});
  ++town.expected_buildings;
  town.expected_parts += 2;
  // An L-shaped house with a hipped roof.
  osm.way({{x0 - 10, 50}, {x0 + 10, 50}, {x0 + 10, 58}, {x0 - 2, 58}, {x0 - 2, 70}, {x0 - 10, 70}},
          {{"building", "house"}, {"building:levels", "2"}, {"roof:shape", "hipped"}, {"roof:height", "3"}});
  ++town.expected_buildings;
  // A self-intersecting (bow-tie) outline, as real data has: repaired, not dropped.
  osm.way({{x0 - 8, 85}, {x0 + 8, 95}, {x0 + 8, 85}, {x0 - 8, 95}}, {{"building", "yes"}});
  ++town.expected_buildings;
  ++town.expected_repaired;
  // A building whose way references a node the file does not hold: skipped and counted.
  const auto a = osm.node({x0 - 5, 110}), b = osm.node({x0 + 5, 110}), c = osm.node({x0 + 5, 118});
  osm.way_from_nodes({a, b, c, 999'999, a}, {{"building", "yes"}});
  ++town.expected_skipped;
  // Not a building.
  osm.way(rectangle({x0, 130.0}, 6.0, 6.0, 0.0), {{"building", "no"}, {"amenity", "parking"}});

  write_file(town.osm_file, osm.document());
  const double half_extent_m = std::max(sx + 3.0, sy + 3.0) * options.block_spacing_m + 300.0;
  write_dem(town, town.dem_file, half_extent_m, options.dem_pixel_m);
  return town;
}

} // namespace ave::world::synth
