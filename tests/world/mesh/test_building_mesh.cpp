#include "ave/world/mesh/building_mesh.hpp"
#include "ave/world/mesh/mesh_checks.hpp"

#include "mesh_fixtures.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>

namespace ave::world {
namespace {

const std::vector<model::RoofShape> kAllRoofs{model::RoofShape::flat,      model::RoofShape::skillion, model::RoofShape::gabled,
                                       model::RoofShape::half_hipped, model::RoofShape::hipped, model::RoofShape::pyramidal,
                                       model::RoofShape::dome,      model::RoofShape::onion,    model::RoofShape::round,
                                       model::RoofShape::gambrel,   model::RoofShape::mansard,  model::RoofShape::saltbox,
                                       model::RoofShape::cone};

model::BuildingShape shape_of(model::RoofShape roof, double min_height_m = 0.0, double height_m = 12.0, double roof_height_m = 4.0) {
  model::BuildingShape s;
  s.min_height_m = min_height_m;
  s.height_m = height_m;
  s.roof_height_m = roof == model::RoofShape::flat ? 0.0 : roof_height_m;
  s.roof_shape = roof;
  return s;
}

struct Figures {
  mesh::MeshCheck check;
  double roof_area_m2 = 0.0;
};

// Builds one volume and checks what every volume must satisfy; returns the figures.
Figures build_and_check(const mesh::GeosContext& geos, const model::Polygon2& footprint, const model::BuildingShape& shape,
                        double ground_z_m, const std::string& label) {
  SCOPED_TRACE(label + " roof=" + std::string(to_string(shape.roof_shape)));
  mesh::VolumeMeshOutcome outcome;
  const model::Mesh mesh = mesh::build_volume_mesh(geos, footprint, shape, ground_z_m, {}, &outcome);
  EXPECT_EQ(outcome.kind, mesh::VolumeMeshOutcome::built) << outcome.reason;
  Figures f;
  f.check = mesh::check_mesh(mesh);
  f.roof_area_m2 = mesh::roof_projected_area_m2(mesh);
  const mesh::MeshCheck& c = f.check;
  EXPECT_TRUE(c.closed()) << "boundary " << c.boundary_edges << " non-manifold " << c.non_manifold_edges
                          << " inconsistent " << c.inconsistent_edges;
  EXPECT_EQ(c.degenerate_triangles, 0u);
  EXPECT_EQ(c.non_finite_values, 0u);
  EXPECT_LT(c.max_normal_error, 1e-4);  // flat shading: every vertex normal is its face's
  const double area = mesh::area_m2(footprint);
  const double floor_z = ground_z_m + shape.min_height_m;
  const double top_z = ground_z_m + shape.height_m;
  const double eaves_z = top_z - shape.roof_height_m;
  // The volume lies between the prism up to the eaves and the prism up to the top.
  EXPECT_GT(c.signed_volume_m3, 0.0);
  EXPECT_GE(c.signed_volume_m3, area * (eaves_z - floor_z) * (1.0 - 1e-6));
  EXPECT_LE(c.signed_volume_m3, area * (top_z - floor_z) * (1.0 + 1e-6));
  // A height field seen from above covers exactly the footprint (snapping moves points by up to 7 µm).
  EXPECT_NEAR(f.roof_area_m2, area, 1e-5 * area);
  // Every vertex is on the floor or between the eaves and the top.
  for (const auto& p : mesh.positions_m) {
    const bool on_floor = p.z() == floor_z;
    EXPECT_TRUE(on_floor || (p.z() >= eaves_z - 1e-9 && p.z() <= top_z + 1e-9)) << p.z();
    EXPECT_GE(p.z(), floor_z);
  }
  for (std::size_t i = 0; i < mesh.normals.size(); ++i) {
    EXPECT_NEAR(mesh.normals[i].norm(), 1.0f, 1e-5f);
    if (mesh.normals[i].z() == 0.0f) {  // a wall: v is up from the floor
      EXPECT_GE(mesh.uvs_m[i].y(), 0.0f);
      EXPECT_NEAR(mesh.uvs_m[i].y(), mesh.positions_m[i].z() - floor_z, 1e-4);
    } else {  // roof and floor: plan coordinates
      EXPECT_NEAR(mesh.uvs_m[i].x(), mesh.positions_m[i].x(), 1e-7 * std::abs(mesh.positions_m[i].x()) + 1e-6);
      EXPECT_NEAR(mesh.uvs_m[i].y(), mesh.positions_m[i].y(), 1e-7 * std::abs(mesh.positions_m[i].y()) + 1e-6);
    }
  }
  return f;
}

TEST(BuildingMesh, FlatRoofsAreExactPrisms) {
  mesh::GeosContext geos;
  std::vector<std::pair<std::string, model::Polygon2>> footprints{
      {"rectangle", test::rectangle(3000.0, -2000.0, 20, 10)},
      {"l_shape", test::l_shape(-45000.5, 12000.25)},
      {"courtyard", test::courtyard(700, 800)},
      {"comb", test::comb(0, 0)}};
  int k = 0;
  for (const auto& star : test::random_stars(11, 30, 512345.0, 5432100.0))
    footprints.emplace_back("star" + std::to_string(k++), mesh::make_valid(geos, star, 0, nullptr).at(0));
  for (const auto& [name, footprint] : footprints) {
    const Figures f = build_and_check(geos, footprint, shape_of(model::RoofShape::flat, 0.0, 9.5), 101.25, name);
    const double area = mesh::area_m2(footprint);
    EXPECT_NEAR(f.check.signed_volume_m3, area * 9.5, 1e-6 * area * 9.5) << name;
    EXPECT_NEAR(f.roof_area_m2, area, 1e-6 * area) << name;
  }
}

TEST(BuildingMesh, FloatingVolumeStartsAtMinHeight) {
  mesh::GeosContext geos;
  const model::Polygon2 footprint = test::rectangle(0, 0, 8, 6);
  const Figures flat = build_and_check(geos, footprint, shape_of(model::RoofShape::flat, 5.0, 15.0), 20.0, "floating");
  EXPECT_NEAR(flat.check.signed_volume_m3, 48.0 * 10.0, 1e-9);
  const model::Mesh mesh = mesh::build_volume_mesh(geos, footprint, shape_of(model::RoofShape::gabled, 5.0, 15.0, 4.0), 20.0);
  double z_min = std::numeric_limits<double>::infinity(), z_max = -z_min;
  for (const auto& p : mesh.positions_m) {
    z_min = std::min(z_min, p.z());
    z_max = std::max(z_max, p.z());
  }
  EXPECT_DOUBLE_EQ(z_min, 25.0);
  EXPECT_DOUBLE_EQ(z_max, 35.0);
  EXPECT_NEAR(mesh::check_mesh(mesh).signed_volume_m3, 48.0 * (6.0 + 2.0), 1e-6);
}

// Analytic volumes on a 20 x 10 rectangle, walls 8 m, roof 4 m: ridge along the long side.
TEST(BuildingMesh, RectangleRoofVolumesMatchAnalyticValues) {
  mesh::GeosContext geos;
  const model::Polygon2 footprint = test::rectangle(250000.0, 4100000.0, 20, 10);
  const double L = 20, W = 10, h = 4, wall = 8, area = L * W;
  const double n = mesh::VolumeMeshOptions{}.curve_segments;
  const std::vector<std::pair<model::RoofShape, double>> expected{
      {model::RoofShape::flat, area * 12.0},
      {model::RoofShape::skillion, area * (wall + h / 2)},
      {model::RoofShape::gabled, area * (wall + h / 2)},
      {model::RoofShape::saltbox, area * (wall + h / 2)},
      {model::RoofShape::hipped, area * wall + W * h * (3 * L - W) / 6},
      {model::RoofShape::pyramidal, area * wall + area * h / 3},
      {model::RoofShape::cone, area * wall + area * h / 3},
      // Gambrel: the half-profile encloses 0.675 of its bounding rectangle.
      {model::RoofShape::gambrel, area * wall + 0.675 * area * h},
      // Barrel: a polygon of n chords per quarter circle.
      {model::RoofShape::round, area * wall + L * n * std::sin(std::numbers::pi / (2 * n)) * (W / 2) * h},
  };
  for (const auto& [roof, volume] : expected) {
    const Figures f = build_and_check(geos, footprint, shape_of(roof), 0.0, "rectangle");
    EXPECT_NEAR(f.check.signed_volume_m3, volume, 1e-6 * volume) << to_string(roof);
  }
}

TEST(BuildingMesh, GabledRidgeFollowsOrientationAndDirection) {
  mesh::GeosContext geos;
  const model::Polygon2 footprint = test::rectangle(0, 0, 20, 10);  // long side east-west
  auto ridge_vertices = [&](const model::BuildingShape& shape, const mesh::VolumeMeshOptions& options = {}) {
    const model::Mesh mesh = mesh::build_volume_mesh(geos, footprint, shape, 0.0, options);
    std::vector<Eigen::Vector2d> ridge;
    for (const auto& p : mesh.positions_m)
      if (std::abs(p.z() - shape.height_m) < 1e-9) ridge.emplace_back(p.x(), p.y());
    return ridge;
  };
  model::BuildingShape along = shape_of(model::RoofShape::gabled);
  for (const auto& p : ridge_vertices(along)) EXPECT_NEAR(p.y(), 5.0, 1e-5);
  model::BuildingShape across = along;
  across.roof_orientation = model::RoofOrientation::across;
  for (const auto& p : ridge_vertices(across)) EXPECT_NEAR(p.x(), 10.0, 1e-5);
  // roof:direction east (90° true): slopes face east/west, so the ridge runs north-south.
  model::BuildingShape east = along;
  east.roof_direction_rad = 0.5 * std::numbers::pi;
  for (const auto& p : ridge_vertices(east)) EXPECT_NEAR(p.x(), 10.0, 1e-5);
  // The same direction with a convergence of 90° is grid north: the ridge runs east-west.
  mesh::VolumeMeshOptions rotated;
  rotated.grid_convergence_rad = 0.5 * std::numbers::pi;
  for (const auto& p : ridge_vertices(east, rotated)) EXPECT_NEAR(p.y(), 5.0, 1e-5);
}

TEST(BuildingMesh, SkillionFallsTowardsRoofDirection) {
  mesh::GeosContext geos;
  model::BuildingShape shape = shape_of(model::RoofShape::skillion);
  shape.roof_direction_rad = 0.0;  // faces north: high in the south, low in the north
  const model::Mesh mesh = mesh::build_volume_mesh(geos, test::rectangle(0, 0, 10, 10), shape, 0.0);
  for (const auto& p : mesh.positions_m) {
    if (p.z() == 0.0) continue;
    const double expected = p.y() == 0.0 ? 12.0 : 8.0;
    if (p.y() == 0.0 || p.y() == 10.0) {
      EXPECT_NEAR(p.z(), expected, 1e-9) << p.transpose();
    }
  }
  EXPECT_NEAR(mesh::check_mesh(mesh).signed_volume_m3, 100.0 * 10.0, 1e-6);
}

TEST(BuildingMesh, EveryRoofOnEveryFootprintIsClosed) {
  mesh::GeosContext geos;
  std::vector<std::pair<std::string, model::Polygon2>> footprints{
      {"rectangle", test::rectangle(-1234.5, 678.25, 23, 11)},
      {"l_shape", test::l_shape(40000, -30000)},
      {"courtyard", test::courtyard(0, 0)},
      {"comb", test::comb(99, 99)}};
  int k = 0;
  for (const auto& star : test::random_stars(23, 15, 1000.0, 2000.0))
    footprints.emplace_back("star" + std::to_string(k++), mesh::make_valid(geos, star, 0, nullptr).at(0));
  std::size_t volumes = 0, triangles = 0;
  for (model::RoofShape roof : kAllRoofs) {
    std::size_t roof_triangles = 0, open = 0;
    double worst_area_error = 0.0;
    for (const auto& [name, footprint] : footprints) {
      for (double min_height : {0.0, 3.0}) {
        const Figures f = build_and_check(geos, footprint, shape_of(roof, min_height, 14.0, 5.0), 55.0, name);
        ++volumes;
        roof_triangles += f.check.triangles;
        open += f.check.closed() ? 0 : 1;
        worst_area_error =
            std::max(worst_area_error, std::abs(f.roof_area_m2 - mesh::area_m2(footprint)) / mesh::area_m2(footprint));
      }
    }
    triangles += roof_triangles;
    std::printf("%-12s volumes %zu open %zu triangles %zu worst roof-area error %.2e\n",
                std::string(to_string(roof)).c_str(), 2 * footprints.size(), open, roof_triangles, worst_area_error);
  }
  EXPECT_EQ(volumes, footprints.size() * kAllRoofs.size() * 2);
  RecordProperty("volumes", static_cast<int>(volumes));
  RecordProperty("triangles", static_cast<int>(triangles));
}

// A 48-gon of radius 10: dome and cone against the solids of revolution they approximate.
TEST(BuildingMesh, CurvedRoofsOnARoundTowerApproximateSolidsOfRevolution) {
  mesh::GeosContext geos;
  model::Polygon2 tower;
  for (int k = 0; k < 48; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 48;
    tower.outer.points_m.emplace_back(5000.0 + 10.0 * std::cos(a), -7000.0 + 10.0 * std::sin(a));
  }
  const double area = mesh::area_m2(tower), h = 6.0, wall = 10.0;
  auto roof_volume = [&](model::RoofShape roof, double& top_seen) {
    const Figures f = build_and_check(geos, tower, shape_of(roof, 0.0, wall + h, h), 0.0, "tower");
    const model::Mesh mesh = mesh::build_volume_mesh(geos, tower, shape_of(roof, 0.0, wall + h, h), 0.0);
    top_seen = -std::numeric_limits<double>::infinity();
    for (const auto& p : mesh.positions_m) top_seen = std::max(top_seen, p.z());
    return f.check.signed_volume_m3 - area * wall;
  };
  double top = 0.0;
  const double cone = roof_volume(model::RoofShape::cone, top);
  EXPECT_NEAR(cone, area * h / 3.0, 1e-6 * area * h);  // exact: a pyramid over the 48-gon
  EXPECT_DOUBLE_EQ(top, wall + h);                      // with its apex
  const double dome = roof_volume(model::RoofShape::dome, top);
  EXPECT_NEAR(dome, 2.0 / 3.0 * area * h, 0.02 * dome);  // half an ellipsoid
  EXPECT_DOUBLE_EQ(top, wall + h);
  const double onion = roof_volume(model::RoofShape::onion, top);
  EXPECT_GT(onion, cone);
  EXPECT_DOUBLE_EQ(top, wall + h);
  const double pyramid = roof_volume(model::RoofShape::pyramidal, top);
  EXPECT_NEAR(pyramid, cone, 1e-9 * cone);
  std::printf("tower 48-gon r=10 h=6: cone %.4f (exact %.4f) dome %.4f (ellipsoid %.4f) onion %.4f m3\n", cone,
              area * h / 3.0, dome, 2.0 / 3.0 * area * h, onion);
}

TEST(BuildingMesh, RoofOnlyPartWithoutWallsIsClosed) {
  mesh::GeosContext geos;
  // A roof-only building:part: min_height at the eaves, so the walls have no height.
  for (model::RoofShape roof : {model::RoofShape::gabled, model::RoofShape::hipped, model::RoofShape::dome, model::RoofShape::pyramidal}) {
    const Figures f = build_and_check(geos, test::rectangle(0, 0, 12, 8), shape_of(roof, 8.0, 12.0, 4.0), 0.0, "roof_only");
    EXPECT_GT(f.check.signed_volume_m3, 0.0);
  }
}

TEST(BuildingMesh, DegenerateInputIsCountedNotMeshed) {
  mesh::GeosContext geos;
  mesh::VolumeMeshOutcome outcome;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(mesh::build_volume_mesh(geos, test::rectangle(0, 0, 5, 5), shape_of(model::RoofShape::flat, 0, 0), 0, {}, &outcome)
                .triangle_count(),
            0u);
  EXPECT_EQ(outcome.kind, mesh::VolumeMeshOutcome::skipped);
  EXPECT_EQ(outcome.reason, "non_positive_height");
  EXPECT_EQ(mesh::build_volume_mesh(geos, test::rectangle(0, nan, 5, 5), shape_of(model::RoofShape::gabled), 0, {}, &outcome)
                .triangle_count(),
            0u);
  EXPECT_EQ(outcome.reason, "nan_coordinate");
  EXPECT_EQ(mesh::build_volume_mesh(geos, test::rectangle(0, 0, 5, 5), shape_of(model::RoofShape::gabled), nan, {}, &outcome)
                .triangle_count(),
            0u);
  EXPECT_EQ(outcome.reason, "non_finite_height");
  EXPECT_EQ(mesh::build_volume_mesh(geos, model::Polygon2{test::ring({{0, 0}, {1, 1}, {2, 2}}), {}}, shape_of(model::RoofShape::hipped),
                              0, {}, &outcome)
                .triangle_count(),
            0u);
  EXPECT_EQ(outcome.reason, "degenerate_footprint");
  // A roof taller than the building is clamped, and the mesh is still closed.
  const model::Mesh tall = mesh::build_volume_mesh(geos, test::rectangle(0, 0, 10, 6), shape_of(model::RoofShape::gabled, 0, 5, 9), 0,
                                      {}, &outcome);
  EXPECT_EQ(outcome.kind, mesh::VolumeMeshOutcome::adjusted);
  EXPECT_EQ(outcome.reason, "roof_taller_than_volume");
  const mesh::MeshCheck c = mesh::check_mesh(tall);
  EXPECT_TRUE(c.closed());
  EXPECT_NEAR(c.signed_volume_m3, 60.0 * 2.5, 1e-6);
}

} // namespace
} // namespace ave::world
namespace ave::world {
namespace {

// A courtyard touching the outer wall at one point: GEOS 3.11 cannot triangulate it whole, the
// mesher cuts it. The walls meet along one vertical line there, which is a true non-manifold
// edge (four wall triangles), and everything else is closed.
TEST(BuildingMesh, CourtyardTouchingTheOuterWallIsMeshed) {
  mesh::GeosContext geos;
  model::Polygon2 p = test::rectangle(0, 0, 10, 10);
  p.holes.push_back(test::ring({{0, 5}, {4, 7}, {4, 3}}));
  const model::Polygon2 footprint = mesh::make_valid(geos, p, 0, nullptr).at(0);
  ASSERT_EQ(footprint.holes.size(), 1u);
  for (model::RoofShape roof : {model::RoofShape::flat, model::RoofShape::gabled, model::RoofShape::dome}) {
    mesh::VolumeMeshOutcome outcome;
    const model::Mesh mesh = mesh::build_volume_mesh(geos, footprint, shape_of(roof), 0, {}, &outcome);
    EXPECT_EQ(outcome.kind, mesh::VolumeMeshOutcome::built) << outcome.reason;
    const mesh::MeshCheck c = mesh::check_mesh(mesh);
    EXPECT_EQ(c.boundary_edges, 0u);
    EXPECT_EQ(c.inconsistent_edges, 0u);
    EXPECT_EQ(c.non_manifold_edges, 1u);
    EXPECT_EQ(c.degenerate_triangles, 0u);
    EXPECT_NEAR(mesh::roof_projected_area_m2(mesh), 92.0, 1e-5 * 92.0);
    if (roof == model::RoofShape::flat) {
      EXPECT_NEAR(c.signed_volume_m3, 92.0 * 12.0, 1e-6 * 92.0 * 12.0);
    }
    EXPECT_GT(c.signed_volume_m3, 92.0 * 8.0);
  }
}

} // namespace
} // namespace ave::world
