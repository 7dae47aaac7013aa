#include "ave/world/build/world_builder.hpp"

#include "ave/base/core/error.hpp"
#include "ave/world/mesh/mesh_checks.hpp"
#include "ave/world/synth/synth_town.hpp"
#include "test_support.hpp"

#include <Eigen/Geometry>
#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <set>

namespace ave::world {
namespace {

using test::ScratchDir;

double footprint_area_from_mesh_floor(const model::Mesh& mesh) {
  // Downward-facing triangles are the floor; their projected area is the footprint's.
  double area = 0.0;
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const Eigen::Vector3d& a = mesh.positions_m[mesh.indices[t]];
    const Eigen::Vector3d& b = mesh.positions_m[mesh.indices[t + 1]];
    const Eigen::Vector3d& c = mesh.positions_m[mesh.indices[t + 2]];
    const Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.z() < 0.0 && std::abs(n.z()) > 0.999 * n.norm()) area += 0.5 * std::abs(n.z());
  }
  return area;
}

double lowest_z(const model::Mesh& mesh) {
  double z = std::numeric_limits<double>::infinity();
  for (const auto& p : mesh.positions_m) z = std::min(z, p.z());
  return z;
}

// Checks that hold for every world: closed, outward, finite meshes; flat roofs as large as
// their footprints; every building standing on its ground.
void expect_sound_world(const build::WorldBuildResult& built) {
  std::size_t flat_checked = 0;
  for (const model::BuiltBuilding& b : built.world.buildings) {
    ASSERT_FALSE(b.volumes.empty()) << b.id.to_string();
    for (const model::BuiltVolume& v : b.volumes) {
      const mesh::MeshCheck check = mesh::check_mesh(v.mesh);
      EXPECT_TRUE(check.closed()) << v.id.to_string() << ": " << check.boundary_edges << " boundary, "
                                  << check.non_manifold_edges << " non-manifold edges";
      EXPECT_EQ(check.non_finite_values, 0U) << v.id.to_string();
      EXPECT_GT(check.signed_volume_m3, 0.0) << v.id.to_string() << ": normals point inward";
      if (v.shape.roof_shape == model::RoofShape::flat && v.shape.min_height_m == 0.0) {
        const double floor = footprint_area_from_mesh_floor(v.mesh);
        const double roof = mesh::roof_projected_area_m2(v.mesh);
        EXPECT_NEAR(roof, floor, 1e-3 * floor) << v.id.to_string();
        ++flat_checked;
      }
    }
    // The lowest point of a building that starts at the ground is its ground.
    const bool grounded = std::any_of(b.volumes.begin(), b.volumes.end(), [](const model::BuiltVolume& v) { return v.shape.min_height_m == 0.0; });
    if (grounded) {
      double z = std::numeric_limits<double>::infinity();
      for (const model::BuiltVolume& v : b.volumes) z = std::min(z, lowest_z(v.mesh));
      EXPECT_NEAR(z, b.base_z_m, 1e-6) << b.id.to_string();
    }
  }
  EXPECT_GT(flat_checked, 0U);
}

TEST(WorldBuild, SyntheticTownBuildsEveryBuildingAndCountsTheRest) {
  ScratchDir dir;
  const synth::SynthTownManifest town = synth::write_synth_town(dir.path());
  build::WorldBuildOptions options;
  options.osm_file = town.osm_file;
  options.dem_file = town.dem_file;
  std::size_t progress_calls = 0;
  const build::WorldBuildResult built = build::build_world(options, [&](std::string_view, std::size_t, std::size_t) { ++progress_calls; });

  EXPECT_EQ(built.stats.buildings, town.expected_buildings);
  EXPECT_EQ(built.world.buildings.size(), town.expected_buildings);
  EXPECT_EQ(built.stats.building_parts, town.expected_parts);
  EXPECT_GE(built.stats.repaired_footprints, town.expected_repaired);
  EXPECT_EQ(built.stats.open_meshes, 0U);
  std::size_t skipped = 0;
  for (const auto& kv : built.stats.skipped) skipped += kv.second;
  EXPECT_EQ(skipped, town.expected_skipped);
  EXPECT_GT(progress_calls, 0U);
  EXPECT_TRUE(built.world.terrain.has_value());
  EXPECT_EQ(built.stats.anchor.utm_zone, 32);
  expect_sound_world(built);
}

TEST(WorldBuild, SyntheticTownStandsOnTheTrueTerrain) {
  ScratchDir dir;
  const synth::SynthTownManifest town = synth::write_synth_town(dir.path());
  build::WorldBuildOptions options;
  options.osm_file = town.osm_file;
  options.dem_file = town.dem_file;
  options.terrain_spacing_m = 2.0;
  const build::WorldBuildResult built = build::build_world(options);
  const model::WorldAnchor& a = built.world.anchor;
  double worst_m = 0.0;
  for (const model::BuiltBuilding& b : built.world.buildings) {
    // The true lowest ground under the footprint: the analytic terrain at the wall bottoms,
    // which include every footprint vertex.
    double lowest_true = std::numeric_limits<double>::infinity();
    for (const model::BuiltVolume& v : b.volumes)
      for (const auto& p : v.mesh.positions_m)
        lowest_true = std::min(lowest_true, synth::synth_terrain_height_m(town, p.x() + a.easting_m, p.y() + a.northing_m));
    worst_m = std::max(worst_m, std::abs(b.base_z_m - lowest_true));
  }
  // The DEM stores float32 at 5 m pixels of a smooth surface; bilinear resampling errs by
  // millimetres, so the ground must match to a few centimetres.
  EXPECT_LT(worst_m, 0.05);
  RecordProperty("worst_ground_error_m", std::to_string(worst_m));
}

TEST(WorldBuild, WithoutDemTheGroundIsSeaLevel) {
  ScratchDir dir;
  const synth::SynthTownManifest town = synth::write_synth_town(dir.path());
  build::WorldBuildOptions options;
  options.osm_file = town.osm_file;
  const build::WorldBuildResult built = build::build_world(options);
  EXPECT_FALSE(built.world.terrain.has_value());
  for (const model::BuiltBuilding& b : built.world.buildings) EXPECT_EQ(b.base_z_m, 0.0);
}

TEST(WorldBuild, BboxSelectsAndEmptyAreasAreErrors) {
  ScratchDir dir;
  const synth::SynthTownManifest town = synth::write_synth_town(dir.path());
  build::WorldBuildOptions options;
  options.osm_file = town.osm_file;
  // A bbox far from the town holds nothing: an error naming the file, no empty world.
  options.bbox = osm::GeoBounds{10.0, 45.0, 10.01, 45.01};
  try {
    (void)build::build_world(options);
    FAIL() << "expected InputError";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), town.osm_file.string());
  }
  // An inverted bbox is rejected before anything is read.
  options.bbox = osm::GeoBounds{7.43, 43.74, 7.42, 43.73};
  EXPECT_THROW((void)build::build_world(options), base::core::InputError);
  EXPECT_THROW((void)build::parse_bbox("7.43,43.74,7.42,43.73"), std::invalid_argument);
  EXPECT_THROW((void)build::parse_bbox("7.4,43.7,7.5"), std::invalid_argument);
  EXPECT_THROW((void)build::parse_bbox("7.4,43.7,7.5,x"), std::invalid_argument);
  EXPECT_THROW((void)build::parse_bbox("7.4,43.7,7.5,43.8,1"), std::invalid_argument);
  const osm::GeoBounds b = build::parse_bbox("7.41,43.72,7.44,43.75");
  EXPECT_DOUBLE_EQ(b.west_deg, 7.41);
  EXPECT_DOUBLE_EQ(b.north_deg, 43.75);
  // A bbox around the west half keeps only part of the town.
  options.bbox = osm::GeoBounds{7.40, 43.70, 7.4246, 43.78};
  const build::WorldBuildResult half = build::build_world(options);
  EXPECT_GT(half.stats.buildings, 0U);
  EXPECT_LT(half.stats.buildings, town.expected_buildings);
}

TEST(WorldBuild, DemThatMissesTheAreaIsAnErrorNamingTheDem) {
  ScratchDir dir;
  const synth::SynthTownManifest town = synth::write_synth_town(dir.path() / "here");
  synth::SynthTownOptions far;
  far.anchor = {45.0, 8.5};
  const synth::SynthTownManifest elsewhere = synth::write_synth_town(dir.path() / "far", far);
  build::WorldBuildOptions options;
  options.osm_file = town.osm_file;
  options.dem_file = elsewhere.dem_file;
  try {
    (void)build::build_world(options);
    FAIL() << "expected InputError";
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), elsewhere.dem_file.string());
  }
}

// Real data: Monaco's OSM buildings on SRTM.
class MonacoWorld : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    const auto osm = test::shared_file("data/geo/monaco-latest.osm.pbf");
    const auto dem = test::shared_file("data/geo/N43E007.hgt");
    if (!osm || !dem) return;
    build::WorldBuildOptions options;
    options.osm_file = *osm;
    options.dem_file = *dem;
    built_ = std::make_unique<build::WorldBuildResult>(build::build_world(options));  // shared by the suite's tests
    dem_path_ = *dem;
  }
  static void TearDownTestSuite() { built_.reset(); }
  void SetUp() override {
    if (built_ == nullptr) GTEST_SKIP() << "../shared/data/geo/monaco-latest.osm.pbf or N43E007.hgt is absent";
  }
  static inline std::unique_ptr<build::WorldBuildResult> built_;
  static inline std::filesystem::path dem_path_;
};

TEST_F(MonacoWorld, EveryMeshIsSound) {
  EXPECT_EQ(built_->stats.open_meshes, 0U);
  EXPECT_GE(built_->stats.buildings, 1624U);  // osmium-tool assembles 1,624 valid building polygons
  expect_sound_world(*built_);
}

TEST_F(MonacoWorld, EveryBuildingOsmiumAssemblesIsBuilt) {
  if (!test::program_available("osmium")) GTEST_SKIP() << "osmium-tool is not installed";
  const auto osm = test::shared_file("data/geo/monaco-latest.osm.pbf");
  test::ScratchDir dir;
  const auto filtered = dir / "buildings.osm.pbf";
  auto r = test::run_process({"osmium", "tags-filter", "-o", filtered.string(), osm->string(), "wr/building"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto text = dir / "areas.txt";
  r = test::run_process({"osmium", "export", "-f", "text", "--geometry-types=polygon", "--add-unique-id=type_id", "-o",
                         text.string(), filtered.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::set<std::string> built_ids;
  for (const model::BuiltBuilding& b : built_->world.buildings) built_ids.insert(b.id.to_string());
  std::ifstream in(text);
  std::string line;
  std::size_t osmium_buildings = 0, missing = 0;
  while (std::getline(in, line)) {
    // "w123 MULTIPOLYGON(...) building=yes,..." — keep objects tagged building (not parts only).
    if (line.find("building=") == std::string::npos || line.find("building=no") != std::string::npos) continue;
    // --add-unique-id=type_id names areas "a<area id>": 2 x way id, or 2 x relation id + 1.
    std::string id = line.substr(0, line.find(' '));
    if (id.size() > 1 && id[0] == 'a') {
      const long long area = std::stoll(id.substr(1));
      id = (area % 2 == 0 ? "w" : "r") + std::to_string(area / 2);
    }
    ++osmium_buildings;
    if (!built_ids.count(id)) {
      ++missing;
      ADD_FAILURE() << id << " is a valid polygon for osmium but was not built";
    }
  }
  EXPECT_GE(osmium_buildings, 1600U);
  EXPECT_EQ(missing, 0U);
  std::printf("osmium valid building polygons: %zu; AVE built: %zu buildings\n", osmium_buildings, built_->stats.buildings);
}

TEST_F(MonacoWorld, BuildingsStandOnTheTerrain) {
  // Independently of AVE's resampling: bilinear interpolation of the raw SRTM posts at each
  // footprint vertex, read straight through GDAL.
  GDALAllRegister();
  GDALDatasetUniquePtr ds(GDALDataset::Open(dem_path_.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  ASSERT_TRUE(ds);
  double gt[6];
  ds->GetGeoTransform(gt);
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  std::vector<float> posts(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  ASSERT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, w, h, posts.data(), w, h, GDT_Float32, 0, 0), CE_None);
  auto raw = [&](double lon, double lat) {
    const double px = (lon - gt[0]) / gt[1] - 0.5, py = (lat - gt[3]) / gt[5] - 0.5;
    const int x0 = static_cast<int>(std::floor(px)), y0 = static_cast<int>(std::floor(py));
    const double fx = px - x0, fy = py - y0;
    auto at = [&](int x, int y) { return static_cast<double>(posts[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)]); };
    return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) + fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
  };
  const base::geo::WorldFrame frame({built_->world.anchor.lat_deg, built_->world.anchor.lon_deg});
  std::vector<double> errors;
  for (const model::BuiltBuilding& b : built_->world.buildings) {
    double lowest = std::numeric_limits<double>::infinity();
    for (const model::BuiltVolume& v : b.volumes)
      for (const auto& p : v.mesh.positions_m) {
        if (std::abs(p.z() - b.base_z_m) > 1e-6) continue;  // wall bottoms: the footprint's vertices
        const base::geo::Geodetic g = frame.to_geodetic(p.head<2>());
        lowest = std::min(lowest, raw(g.lon_deg, g.lat_deg));
      }
    if (std::isfinite(lowest)) errors.push_back(b.base_z_m - lowest);
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end(), [](double x, double y) { return std::abs(x) < std::abs(y); });
  const double median = std::abs(errors[errors.size() / 2]);
  const double p99 = std::abs(errors[errors.size() * 99 / 100]);
  std::printf("ground vs raw SRTM at footprint vertices: median |error| %.3f m, 99th percentile %.3f m, max %.3f m\n", median, p99,
              std::abs(errors.back()));
  // SRTM stores whole metres: the ground must agree to that resolution.
  EXPECT_LE(median, 1.0);
  EXPECT_LE(p99, 1.0);
}

} // namespace
} // namespace ave::world
