#include "ave/world/build/world_builder.hpp"

#include "ave/base/core/error.hpp"
#include "ave/world/mesh/building_mesh.hpp"
#include "ave/world/mesh/mesh_checks.hpp"
#include "ave/world/mesh/polygon_ops.hpp"
#include "ave/world/shape/s3db_tags.hpp"
#include "ave/world/terrain/terrain.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace ave::world::build {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// A feature projected into W and repaired: the polygons it will be meshed from.
struct ProjectedFeature {
  const osm::OsmFeature* source = nullptr;
  model::MultiPolygon2 polygons;
  terrain::Box2 bounds;
  double area_m2 = 0.0;
};

terrain::Box2 empty_box() {
  constexpr double inf = std::numeric_limits<double>::infinity();
  return terrain::Box2{Eigen::Vector2d(inf, inf), Eigen::Vector2d(-inf, -inf)};
}

void extend(terrain::Box2& box, const Eigen::Vector2d& p) {
  box.min_m = box.min_m.cwiseMin(p);
  box.max_m = box.max_m.cwiseMax(p);
}

bool box_contains(const terrain::Box2& box, const Eigen::Vector2d& p) {
  return p.x() >= box.min_m.x() && p.x() <= box.max_m.x() && p.y() >= box.min_m.y() && p.y() <= box.max_m.y();
}

// Even-odd ray crossing: holes count as outside because they add one crossing each.
bool ring_contains(const model::Ring2& ring, const Eigen::Vector2d& p) {
  bool inside = false;
  const auto& pts = ring.points_m;
  for (std::size_t i = 0, j = pts.size() - 1; i < pts.size(); j = i++) {
    const Eigen::Vector2d& a = pts[i];
    const Eigen::Vector2d& b = pts[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x_cross = (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x();
      if (p.x() < x_cross) inside = !inside;
    }
  }
  return inside;
}

bool polygon_contains(const model::Polygon2& poly, const Eigen::Vector2d& p) {
  if (!ring_contains(poly.outer, p)) return false;
  return std::none_of(poly.holes.begin(), poly.holes.end(), [&](const model::Ring2& h) { return ring_contains(h, p); });
}

bool feature_contains(const ProjectedFeature& f, const Eigen::Vector2d& p) {
  if (!box_contains(f.bounds, p)) return false;
  return std::any_of(f.polygons.begin(), f.polygons.end(), [&](const model::Polygon2& poly) { return polygon_contains(poly, p); });
}

// A point inside the feature's largest polygon: the centroid of its largest triangle, which,
// unlike the polygon's centroid, cannot fall outside a concave or holed footprint.
Eigen::Vector2d interior_point(const mesh::GeosContext& geos, const ProjectedFeature& f) {
  const model::Polygon2* largest = &f.polygons.front();
  double largest_area = -1.0;
  for (const model::Polygon2& p : f.polygons) {
    const double a = mesh::area_m2(p);
    if (a > largest_area) {
      largest_area = a;
      largest = &p;
    }
  }
  Eigen::Vector2d best = largest->outer.points_m.front();
  double best_area = -1.0;
  for (const mesh::Triangle2& t : mesh::triangulate(geos, *largest)) {
    const double a = 0.5 * std::abs((t.v[1] - t.v[0]).x() * (t.v[2] - t.v[0]).y() -
                                    (t.v[1] - t.v[0]).y() * (t.v[2] - t.v[0]).x());
    if (a > best_area) {
      best_area = a;
      best = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
    }
  }
  return best;
}

model::Polygon2 project(const base::geo::WorldFrame& frame, const osm::GeoPolygon& g) {
  auto ring = [&](const osm::GeoRing& r) {
    model::Ring2 out;
    out.points_m.reserve(r.points.size());
    for (const osm::LonLat& ll : r.points) out.points_m.push_back(frame.to_local_m({ll.lat_deg, ll.lon_deg}));
    return out;
  };
  model::Polygon2 p;
  p.outer = ring(g.outer);
  for (const osm::GeoRing& h : g.holes) p.holes.push_back(ring(h));
  return p;
}

std::vector<ProjectedFeature> project_and_repair(const std::vector<osm::OsmFeature>& features, const base::geo::WorldFrame& frame,
                                                 const mesh::GeosContext& geos, const WorldBuildOptions& options,
                                                 WorldBuildStats& stats) {
  std::vector<ProjectedFeature> out;
  out.reserve(features.size());
  for (const osm::OsmFeature& f : features) {
    ProjectedFeature pf;
    pf.source = &f;
    pf.bounds = empty_box();
    bool repaired = false;
    std::string drop_reason;
    for (const osm::GeoPolygon& g : f.polygons) {
      mesh::RepairOutcome outcome;
      model::MultiPolygon2 valid = mesh::make_valid(geos, project(frame, g), options.min_footprint_area_m2, &outcome);
      if (outcome.kind == mesh::RepairOutcome::Kind::repaired) repaired = true;
      if (outcome.kind == mesh::RepairOutcome::Kind::dropped) drop_reason = outcome.reason;
      for (model::Polygon2& p : valid) {
        for (const auto& pt : p.outer.points_m) extend(pf.bounds, pt);
        pf.area_m2 += mesh::area_m2(p);
        pf.polygons.push_back(std::move(p));
      }
    }
    if (pf.polygons.empty()) {
      ++stats.skipped["invalid_geometry_" + (drop_reason.empty() ? std::string("empty") : drop_reason)];
      continue;
    }
    if (repaired || f.needs_repair) ++stats.repaired_footprints;
    out.push_back(std::move(pf));
  }
  return out;
}

void count_warnings(const model::BuildingShape& shape, WorldBuildStats& stats) {
  for (const std::string& w : shape.warnings) {
    const auto eq = w.find('=');
    ++stats.warnings["tag_" + (eq == std::string::npos ? w : w.substr(0, eq))];
  }
}

} // namespace

void WorldBuildStats::add_stage(std::string stage, double seconds) {
  for (StageTiming& t : stages) {
    if (t.stage == stage) {
      t.seconds += seconds;
      return;
    }
  }
  stages.push_back({std::move(stage), seconds});
}

nlohmann::json WorldBuildStats::to_json() const {
  nlohmann::json j;
  j["buildings"] = buildings;
  j["building_parts"] = building_parts;
  j["volumes"] = volumes;
  j["repaired_footprints"] = repaired_footprints;
  j["orphan_parts"] = orphan_parts;
  j["open_meshes"] = open_meshes;
  j["skipped"] = nlohmann::json::object();
  std::size_t skipped_total = 0;
  for (const auto& [reason, n] : skipped) {
    j["skipped"][reason] = n;
    skipped_total += n;
  }
  j["skipped_total"] = skipped_total;
  j["warnings"] = nlohmann::json::object();
  for (const auto& [reason, n] : warnings) j["warnings"][reason] = n;
  j["triangles"] = triangles;
  j["building_triangles"] = building_triangles;
  j["terrain_triangles"] = terrain_triangles;
  j["terrain_nodata_samples"] = terrain_nodata_samples;
  j["anchor"] = {{"lat", anchor.lat_deg},
                 {"lon", anchor.lon_deg},
                 {"utm_zone", anchor.utm_zone},
                 {"northern", anchor.northern_hemisphere},
                 {"easting_m", anchor.easting_m},
                 {"northing_m", anchor.northing_m}};
  nlohmann::json timings = nlohmann::json::object();
  double total = 0.0;
  for (const StageTiming& t : stages) {
    timings[t.stage + "_s"] = t.seconds;
    total += t.seconds;
  }
  timings["total_s"] = total;
  j["timings"] = timings;
  return j;
}

osm::GeoBounds parse_bbox(std::string_view text) {
  double v[4] = {0, 0, 0, 0};
  std::size_t pos = 0;
  for (int i = 0; i < 4; ++i) {
    const std::size_t comma = text.find(',', pos);
    const std::string_view field = text.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos);
    if (field.empty() || (i < 3 && comma == std::string_view::npos) || (i == 3 && comma != std::string_view::npos))
      throw std::invalid_argument(fmt::format("bbox '{}' is not W,S,E,N (four numbers in degrees)", text));
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), v[i]);
    if (ec != std::errc{} || end != field.data() + field.size() || !std::isfinite(v[i]))
      throw std::invalid_argument(fmt::format("bbox '{}': '{}' is not a number", text, field));
    pos = comma + 1;
  }
  osm::GeoBounds b{v[0], v[1], v[2], v[3]};
  if (b.west_deg < -180 || b.east_deg > 180 || b.south_deg < -90 || b.north_deg > 90)
    throw std::invalid_argument(fmt::format("bbox '{}' is outside [-180,180] x [-90,90]", text));
  if (!(b.west_deg < b.east_deg) || !(b.south_deg < b.north_deg))
    throw std::invalid_argument(fmt::format("bbox '{}' is empty: west must be < east and south < north", text));
  return b;
}

WorldBuildResult build_world(const WorldBuildOptions& options, const BuildProgress& progress) {
  const std::string osm_name = options.osm_file.string();
  if (!(options.terrain_spacing_m > 0.0)) throw std::invalid_argument("terrain spacing must be > 0 m");
  if (options.bbox && (!(options.bbox->west_deg < options.bbox->east_deg) || !(options.bbox->south_deg < options.bbox->north_deg)))
    throw base::core::InputError("--bbox", "the bbox is empty: west must be < east and south < north");

  WorldBuildResult result;
  WorldBuildStats& stats = result.stats;

  osm::OsmReadOptions read_options;
  read_options.bbox = options.bbox;
  const osm::OsmReadResult osm = osm::read_osm_buildings(options.osm_file, read_options);
  stats.add_stage("read", osm.read_s);
  stats.add_stage("assemble", osm.assemble_s);
  for (const auto& [reason, n] : osm.skipped) stats.skipped[reason] += n;
  if (osm.buildings.empty() && osm.parts.empty()) {
    throw base::core::InputError(osm_name, options.bbox ? fmt::format("no buildings intersect the bbox {},{},{},{}", options.bbox->west_deg,
                                                          options.bbox->south_deg, options.bbox->east_deg, options.bbox->north_deg)
                                            : std::string("the file holds no buildings"));
  }

  // Anchor: the caller's, else the centre of the bbox, else of the data, so W's origin sits
  // in the middle of the area and float offsets stay small everywhere.
  base::geo::Geodetic anchor;
  if (options.anchor) anchor = *options.anchor;
  else if (options.bbox) anchor = {0.5 * (options.bbox->south_deg + options.bbox->north_deg), 0.5 * (options.bbox->west_deg + options.bbox->east_deg)};
  else anchor = {0.5 * (osm.bounds->south_deg + osm.bounds->north_deg), 0.5 * (osm.bounds->west_deg + osm.bounds->east_deg)};
  if (osm.bounds && osm.bounds->east_deg - osm.bounds->west_deg > 12.0)
    throw base::core::InputError(osm_name, fmt::format("its buildings span longitudes {:.3f} to {:.3f} ({:.1f} degrees: across the "
                                                       "antimeridian, or wider than one UTM zone holds); give --bbox",
                                                       osm.bounds->west_deg, osm.bounds->east_deg,
                                                       osm.bounds->east_deg - osm.bounds->west_deg));
  const base::geo::WorldFrame frame(anchor);
  model::WorldAnchor& wa = result.world.anchor;
  wa.lat_deg = anchor.lat_deg;
  wa.lon_deg = anchor.lon_deg;
  wa.utm_zone = frame.projection().zone().zone;
  wa.northern_hemisphere = frame.projection().zone().northern;
  wa.easting_m = frame.origin_easting_m();
  wa.northing_m = frame.origin_northing_m();
  stats.anchor = wa;
  // Roof directions are tagged against true north; W's y axis is grid north.
  const double convergence_rad = frame.grid_convergence_rad(anchor);

  const mesh::GeosContext geos;
  auto t_assemble = Clock::now();
  // One UTM zone holds a few degrees of longitude: data across the antimeridian, or spread over a
  // continent, is an input this world cannot be made of (say so, naming the file), not a fault.
  std::vector<ProjectedFeature> buildings, parts;
  try {
    buildings = project_and_repair(osm.buildings, frame, geos, options, stats);
    parts = project_and_repair(osm.parts, frame, geos, options, stats);
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError(osm_name, fmt::format("its buildings cannot be placed in the UTM zone {} of the anchor "
                                                       "({:.6f}, {:.6f}): {}; give --bbox to build a smaller area",
                                                       wa.utm_zone, anchor.lat_deg, anchor.lon_deg, e.what()));
  }

  // S3DB: a building with parts is drawn by its parts only. A part belongs to the smallest
  // building containing an interior point of it.
  std::vector<std::vector<std::size_t>> parts_of(buildings.size());
  std::vector<std::size_t> orphans;
  for (std::size_t pi = 0; pi < parts.size(); ++pi) {
    const Eigen::Vector2d p = interior_point(geos, parts[pi]);
    std::size_t owner = buildings.size();
    for (std::size_t bi = 0; bi < buildings.size(); ++bi) {
      if (feature_contains(buildings[bi], p) && (owner == buildings.size() || buildings[bi].area_m2 < buildings[owner].area_m2))
        owner = bi;
    }
    if (owner == buildings.size()) orphans.push_back(pi);
    else parts_of[owner].push_back(pi);
  }
  stats.orphan_parts = orphans.size();
  stats.add_stage("assemble", seconds_since(t_assemble));

  terrain::Box2 extent = empty_box();
  for (const auto* list : {&buildings, &parts})
    for (const ProjectedFeature& f : *list) {
      extend(extent, f.bounds.min_m);
      extend(extent, f.bounds.max_m);
    }

  std::optional<terrain::TerrainGrid> terrain;
  if (options.dem_file) {
    const auto t_terrain = Clock::now();
    const Eigen::Vector2d margin(options.terrain_margin_m, options.terrain_margin_m);
    terrain::TerrainOptions terrain_options;
    terrain_options.spacing_m = options.terrain_spacing_m;
    terrain::TerrainReport report;
    terrain = terrain::load_terrain(*options.dem_file, frame, terrain::Box2{extent.min_m - margin, extent.max_m + margin}, terrain_options, &report);
    stats.terrain_nodata_samples = report.nodata_samples;
    model::Mesh mesh = terrain::terrain_mesh(*terrain);
    stats.terrain_triangles = mesh.triangle_count();
    result.world.terrain = std::move(mesh);
    stats.add_stage("terrain", seconds_since(t_terrain));
  }

  const auto t_mesh = Clock::now();
  mesh::VolumeMeshOptions mesh_options;
  mesh_options.grid_convergence_rad = convergence_rad;

  // One volume per polygon: a repaired outline can fall apart into pieces that touch at a point,
  // and each piece is a closed solid of its own.
  auto mesh_volumes = [&](const ProjectedFeature& f, bool is_part, double ground_z_m) {
    std::vector<model::BuiltVolume> volumes;
    const model::BuildingShape shape = shape::interpret_building_tags(f.source->tags, is_part);
    count_warnings(shape, stats);
    for (const model::Polygon2& poly : f.polygons) {
      model::BuiltVolume v;
      v.id = f.source->id;
      v.shape = shape;
      mesh::VolumeMeshOutcome outcome;
      v.mesh = mesh::build_volume_mesh(geos, poly, v.shape, ground_z_m, mesh_options, &outcome);
      if (outcome.kind == mesh::VolumeMeshOutcome::skipped) ++stats.skipped["volume_" + outcome.reason];
      else if (outcome.kind == mesh::VolumeMeshOutcome::adjusted) ++stats.warnings["volume_" + outcome.reason];
      if (v.mesh.indices.empty()) continue;
      if (!mesh::check_mesh(v.mesh).closed()) ++stats.open_meshes;
      volumes.push_back(std::move(v));
    }
    return volumes;
  };
  // The ground of a building: the lowest terrain under everything it stands on, so that no
  // wall floats above a slope (walls reach down to it on the uphill side).
  auto ground_under = [&](const std::vector<const ProjectedFeature*>& footprints) -> std::optional<double> {
    if (!terrain) return 0.0;
    std::optional<double> lowest;
    for (const ProjectedFeature* f : footprints)
      for (const model::Polygon2& poly : f->polygons)
        if (auto h = terrain->min_height_under_m(poly); h && (!lowest || *h < *lowest)) lowest = h;
    return lowest;
  };

  const std::size_t total = buildings.size() + orphans.size();
  std::size_t done = 0;
  auto build_one = [&](const ProjectedFeature& outline, const std::vector<std::size_t>& part_indices, bool outline_is_part) {
    std::vector<const ProjectedFeature*> footprints{&outline};
    for (std::size_t pi : part_indices) footprints.push_back(&parts[pi]);
    const std::optional<double> ground = ground_under(footprints);
    if (!ground) {
      ++stats.skipped["no_terrain_under_footprint"];
      return;
    }
    model::BuiltBuilding b;
    b.id = outline.source->id;
    b.tags = outline.source->tags;
    b.base_z_m = *ground;
    auto add = [&](std::vector<model::BuiltVolume> volumes, bool counts_as_part) {
      if (volumes.empty()) return;  // skipped and counted by mesh_volumes
      if (counts_as_part) ++stats.building_parts;
      for (model::BuiltVolume& v : volumes) b.volumes.push_back(std::move(v));
    };
    if (part_indices.empty()) add(mesh_volumes(outline, outline_is_part, *ground), outline_is_part);
    else
      for (std::size_t pi : part_indices) add(mesh_volumes(parts[pi], true, *ground), true);
    if (b.volumes.empty()) {
      ++stats.skipped["no_buildable_volume"];
      return;
    }
    for (const model::BuiltVolume& v : b.volumes) stats.building_triangles += v.mesh.triangle_count();
    stats.volumes += b.volumes.size();
    ++stats.buildings;
    result.world.buildings.push_back(std::move(b));
  };
  for (std::size_t bi = 0; bi < buildings.size(); ++bi) {
    build_one(buildings[bi], parts_of[bi], false);
    if (progress && (++done % 256 == 0 || done == total)) progress("mesh", done, total);
  }
  for (std::size_t pi : orphans) {
    build_one(parts[pi], {}, true);
    if (progress && (++done % 256 == 0 || done == total)) progress("mesh", done, total);
  }
  stats.triangles = stats.building_triangles + stats.terrain_triangles;
  stats.add_stage("mesh", seconds_since(t_mesh));

  if (result.world.buildings.empty()) throw base::core::InputError(osm_name, "no building could be built (see the skip counts)");
  result.world.attribution = options.dem_file ? "© OpenStreetMap contributors; terrain: " + options.dem_file->filename().string()
                                              : "© OpenStreetMap contributors";
  spdlog::info("{}: built {} buildings ({} parts, {} volumes, {} triangles); {} footprints repaired; {} skipped", osm_name,
               stats.buildings, stats.building_parts, stats.volumes, stats.triangles, stats.repaired_footprints,
               [&] {
                 std::size_t n = 0;
                 for (const auto& kv : stats.skipped) n += kv.second;
                 return n;
               }());
  return result;
}

model::WorldModel build_square_area(const SquareAreaOptions& options) {
  if (!(options.half_size_m > 0.0)) throw std::invalid_argument("square area: half_size_m must be > 0");
  // A spherical metres-per-degree is enough here: the square only selects buildings.
  constexpr double kMetresPerDegreeLat = 111320.0;
  constexpr double kRadPerDeg = std::numbers::pi / 180.0;
  const double dlat = options.half_size_m / kMetresPerDegreeLat;
  const double dlon = options.half_size_m / (kMetresPerDegreeLat * std::cos(options.centre_lat_deg * kRadPerDeg));
  WorldBuildOptions b;
  b.osm_file = options.osm_file;
  b.dem_file = options.dem_file;
  b.bbox = osm::GeoBounds{options.centre_lon_deg - dlon, options.centre_lat_deg - dlat, options.centre_lon_deg + dlon,
                     options.centre_lat_deg + dlat};
  b.anchor = base::geo::Geodetic{options.centre_lat_deg, options.centre_lon_deg};
  b.terrain_spacing_m = options.terrain_spacing_m;
  return build_world(b).world;
}

} // namespace ave::world::build
