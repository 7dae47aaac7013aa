#include "ave/world/mesh/polygon_ops.hpp"

#include "mesh_fixtures.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <set>

namespace ave::world {
namespace {

using test::ring;

double total_area(const model::MultiPolygon2& parts) {
  double area = 0.0;
  for (const auto& p : parts) area += mesh::area_m2(p);
  return area;
}

void expect_normalised(const model::MultiPolygon2& parts) {
  for (const auto& p : parts) {
    EXPECT_GT(mesh::signed_area_m2(p.outer), 0.0);
    for (const auto& h : p.holes) EXPECT_LT(mesh::signed_area_m2(h), 0.0);
  }
}

TEST(PolygonOps, GeosContextIsMovable) {
  mesh::GeosContext a;
  mesh::GeosContext b(std::move(a));
  mesh::GeosContext c;
  c = std::move(b);
  mesh::RepairOutcome outcome;
  EXPECT_EQ(mesh::make_valid(c, test::rectangle(0, 0, 2, 3), 0.0, &outcome).size(), 1u);
  EXPECT_THROW(static_cast<void>(a.handle()), mesh::GeosError);  // NOLINT(bugprone-use-after-move)
}

TEST(PolygonOps, AreaIsShoelaceWithHolesSubtracted) {
  EXPECT_DOUBLE_EQ(mesh::area_m2(test::rectangle(1e5, -3e6, 20, 10)), 200.0);
  EXPECT_DOUBLE_EQ(mesh::area_m2(test::courtyard(0, 0)), 540.0);
  EXPECT_DOUBLE_EQ(mesh::area_m2(test::l_shape(0, 0)), 300.0);
  EXPECT_DOUBLE_EQ(mesh::area_m2(test::comb(0, 0)), 400.0);
  model::Ring2 cw = test::rectangle(0, 0, 2, 3).outer;
  std::reverse(cw.points_m.begin(), cw.points_m.end());
  EXPECT_DOUBLE_EQ(mesh::signed_area_m2(cw), -6.0);
}

TEST(PolygonOps, ValidPolygonIsKeptExactlyAndOriented) {
  mesh::GeosContext geos;
  model::Polygon2 cw = test::rectangle(500000.25, 4000000.5, 12, 7);
  std::reverse(cw.outer.points_m.begin(), cw.outer.points_m.end());
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(geos, cw, 1.0, &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::valid);
  EXPECT_EQ(outcome.reason, "");
  ASSERT_EQ(out.size(), 1u);
  EXPECT_DOUBLE_EQ(mesh::area_m2(out[0]), 84.0);
  expect_normalised(out);
  std::set<std::pair<double, double>> in, got;
  for (const auto& p : cw.outer.points_m) in.insert({p.x(), p.y()});
  for (const auto& p : out[0].outer.points_m) got.insert({p.x(), p.y()});
  EXPECT_EQ(in, got);  // bit-identical coordinates
}

TEST(PolygonOps, BowTieIsRepairedIntoItsTwoLobes) {
  mesh::GeosContext geos;
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(geos, model::Polygon2{ring({{0, 0}, {2, 2}, {2, 0}, {0, 2}}), {}}, 0.0, &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::repaired);
  EXPECT_NE(outcome.reason.find("self_intersection"), std::string::npos) << outcome.reason;
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(mesh::area_m2(out[0]), 1.0, 1e-12);
  EXPECT_NEAR(mesh::area_m2(out[1]), 1.0, 1e-12);
  expect_normalised(out);
}

TEST(PolygonOps, SpikeIsRemoved) {
  mesh::GeosContext geos;
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(
      geos, model::Polygon2{ring({{0, 0}, {10, 0}, {10, 5}, {15, 5}, {10, 5}, {10, 10}, {0, 10}}), {}}, 0.0, &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::repaired);
  EXPECT_NE(outcome.reason.find("spike"), std::string::npos) << outcome.reason;
  ASSERT_EQ(out.size(), 1u);
  EXPECT_DOUBLE_EQ(mesh::area_m2(out[0]), 100.0);
  for (const auto& p : out[0].outer.points_m) EXPECT_LE(p.x(), 10.0);
}

TEST(PolygonOps, RepeatedPointsAreRemoved) {
  mesh::GeosContext geos;
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(
      geos, model::Polygon2{ring({{0, 0}, {0, 0}, {10, 0}, {10, 10}, {10, 10}, {10, 10}, {0, 10}, {0, 0}}), {}}, 0.0,
      &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::repaired);
  EXPECT_EQ(outcome.reason, "repeated_points");
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].outer.points_m.size(), 4u);
  EXPECT_DOUBLE_EQ(mesh::area_m2(out[0]), 100.0);
}

TEST(PolygonOps, ClosingPointAloneIsNotARepair) {
  mesh::GeosContext geos;
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(geos, model::Polygon2{ring({{0, 0}, {4, 0}, {4, 4}, {0, 0}}), {}}, 0.0, &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::valid);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].outer.points_m.size(), 3u);
}

TEST(PolygonOps, NonFiniteCoordinatesAreDropped) {
  mesh::GeosContext geos;
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    mesh::RepairOutcome outcome;
    const auto out = mesh::make_valid(geos, model::Polygon2{ring({{0, 0}, {10, 0}, {bad, 10}, {0, 10}}), {}}, 0.0, &outcome);
    EXPECT_TRUE(out.empty());
    EXPECT_EQ(outcome.kind, mesh::RepairOutcome::dropped);
    EXPECT_EQ(outcome.reason, "nan_coordinate");
  }
  mesh::RepairOutcome outcome;
  model::Polygon2 nan_hole = test::rectangle(0, 0, 10, 10);
  nan_hole.holes.push_back(ring({{1, 1}, {std::numeric_limits<double>::quiet_NaN(), 2}, {2, 2}}));
  EXPECT_TRUE(mesh::make_valid(geos, nan_hole, 0.0, &outcome).empty());
  EXPECT_EQ(outcome.reason, "nan_coordinate");
}

TEST(PolygonOps, TooFewPointsAndZeroAreaAreDropped) {
  mesh::GeosContext geos;
  mesh::RepairOutcome outcome;
  EXPECT_TRUE(mesh::make_valid(geos, model::Polygon2{ring({{0, 0}, {1, 1}}), {}}, 0.0, &outcome).empty());
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::dropped);
  EXPECT_EQ(outcome.reason, "too_few_points");
  EXPECT_TRUE(mesh::make_valid(geos, model::Polygon2{ring({{0, 0}, {1, 1}, {1, 1}, {0, 0}}), {}}, 0.0, &outcome).empty());
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::dropped);
  // Collinear points enclose nothing.
  EXPECT_TRUE(mesh::make_valid(geos, model::Polygon2{ring({{0, 0}, {1, 0}, {3, 0}, {2, 0}}), {}}, 0.0, &outcome).empty());
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::dropped);
  EXPECT_FALSE(outcome.reason.empty());
  // Below the minimum area.
  EXPECT_TRUE(mesh::make_valid(geos, test::rectangle(0, 0, 0.5, 0.5), 1.0, &outcome).empty());
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::dropped);
  EXPECT_EQ(outcome.reason, "below_min_area");
  // A null outcome pointer is allowed.
  EXPECT_TRUE(mesh::make_valid(geos, model::Polygon2{}, 0.0, nullptr).empty());
}

TEST(PolygonOps, PolygonWithHoleStaysValidAndOriented) {
  mesh::GeosContext geos;
  model::Polygon2 p = test::courtyard(100, 200);
  std::reverse(p.holes[0].points_m.begin(), p.holes[0].points_m.end());  // hole CCW: wrong
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(geos, p, 0.0, &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::valid);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].holes.size(), 1u);
  EXPECT_DOUBLE_EQ(mesh::area_m2(out[0]), 540.0);
  expect_normalised(out);
}

TEST(PolygonOps, HoleTouchingTheOuterRingAtAPointIsValid) {
  mesh::GeosContext geos;
  model::Polygon2 p = test::rectangle(0, 0, 10, 10);
  p.holes.push_back(ring({{0, 5}, {4, 7}, {4, 3}}));  // touches the west side at (0, 5)
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(geos, p, 0.0, &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::valid) << outcome.reason;
  EXPECT_DOUBLE_EQ(total_area(out), 100.0 - 8.0);
}

TEST(PolygonOps, HoleAlongTheOuterRingIsRepaired) {
  mesh::GeosContext geos;
  model::Polygon2 p = test::rectangle(0, 0, 10, 10);
  p.holes.push_back(ring({{0, 2}, {0, 6}, {4, 6}, {4, 2}}));  // shares part of the west side
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(geos, p, 0.0, &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::repaired);
  EXPECT_NEAR(total_area(out), 100.0 - 16.0, 1e-9);
  expect_normalised(out);
}

TEST(PolygonOps, HoleOutsideTheShellIsRepaired) {
  mesh::GeosContext geos;
  model::Polygon2 p = test::rectangle(0, 0, 10, 10);
  p.holes.push_back(ring({{20, 20}, {20, 22}, {22, 22}, {22, 20}}));
  mesh::RepairOutcome outcome;
  const auto out = mesh::make_valid(geos, p, 0.0, &outcome);
  EXPECT_EQ(outcome.kind, mesh::RepairOutcome::repaired);
  EXPECT_NE(outcome.reason.find("invalid_hole"), std::string::npos) << outcome.reason;
  EXPECT_GT(total_area(out), 0.0);
}

// Triangulation: sums to the area, counter-clockwise, only the polygon's own vertices.
void expect_exact_triangulation(const mesh::GeosContext& geos, const model::Polygon2& polygon) {
  const auto triangles = mesh::triangulate(geos, polygon);
  std::set<std::pair<double, double>> vertices;
  std::size_t vertex_count = polygon.outer.points_m.size();
  for (const auto& p : polygon.outer.points_m) vertices.insert({p.x(), p.y()});
  for (const auto& h : polygon.holes) {
    vertex_count += h.points_m.size();
    for (const auto& p : h.points_m) vertices.insert({p.x(), p.y()});
  }
  double sum = 0.0;
  std::set<std::pair<double, double>> used;
  for (const auto& t : triangles) {
    EXPECT_GT(area_m2(t), 0.0);
    sum += area_m2(t);
    for (const auto& v : t.v) {
      EXPECT_TRUE(vertices.count({v.x(), v.y()})) << "Steiner point " << v.transpose();
      used.insert({v.x(), v.y()});
    }
  }
  EXPECT_NEAR(sum, mesh::area_m2(polygon), 1e-9 * mesh::area_m2(polygon));
  EXPECT_EQ(used.size(), vertices.size());  // every vertex, collinear ones included
  // A polygon with h holes and n vertices has n + 2h - 2 triangles.
  EXPECT_EQ(triangles.size(), vertex_count + 2 * polygon.holes.size() - 2);
}

TEST(PolygonOps, TriangulationCoversLShapeCourtyardAndComb) {
  mesh::GeosContext geos;
  expect_exact_triangulation(geos, test::l_shape(0, 0));
  expect_exact_triangulation(geos, test::l_shape(612345.5, 5432100.25));
  expect_exact_triangulation(geos, mesh::make_valid(geos, test::courtyard(10, -20), 0, nullptr).at(0));
  expect_exact_triangulation(geos, test::comb(-3000, 7000));
  // Collinear vertices along a side are kept (neighbouring faces need them).
  expect_exact_triangulation(geos, model::Polygon2{ring({{0, 0}, {5, 0}, {10, 0}, {10, 10}, {0, 10}}), {}});
}

TEST(PolygonOps, TriangulationCoversRandomStars) {
  mesh::GeosContext geos;
  int checked = 0;
  for (const auto& star : test::random_stars(7, 200, 1234.5, -987.25)) {
    const auto valid = mesh::make_valid(geos, star, 0.0, nullptr);
    ASSERT_EQ(valid.size(), 1u);
    expect_exact_triangulation(geos, valid[0]);
    ++checked;
  }
  EXPECT_EQ(checked, 200);
}

} // namespace
} // namespace ave::world
