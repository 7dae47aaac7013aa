#include "ave/world/mesh/mesh_checks.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <array>

#include <limits>

namespace ave::world {
namespace {

// A unit cube with shared corner positions but per-face vertices, 12 triangles facing out.
model::Mesh cube(double size_m) {
  model::Mesh m;
  const std::array<std::array<int, 4>, 6> faces{{{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                                 {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}}};
  auto corner = [&](int i) {
    return Eigen::Vector3d((i == 1 || i == 2 || i == 5 || i == 6) ? size_m : 0.0,
                           (i == 2 || i == 3 || i == 6 || i == 7) ? size_m : 0.0, i >= 4 ? size_m : 0.0);
  };
  for (const auto& f : faces) {
    const auto base = static_cast<std::uint32_t>(m.positions_m.size());
    const Eigen::Vector3d n = (corner(f[1]) - corner(f[0])).cross(corner(f[2]) - corner(f[0])).normalized();
    for (int i : f) {
      m.positions_m.push_back(corner(i));
      m.normals.push_back(n.cast<float>());
      m.uvs_m.emplace_back(0.0f, 0.0f);
    }
    m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }
  return m;
}

TEST(MeshChecks, CubeIsClosedWithItsVolume) {
  const mesh::MeshCheck c = mesh::check_mesh(cube(2.0));
  EXPECT_TRUE(c.closed());
  EXPECT_EQ(c.triangles, 12u);
  EXPECT_EQ(c.welded_vertices, 8u);
  EXPECT_EQ(c.boundary_edges, 0u);
  EXPECT_EQ(c.degenerate_triangles, 0u);
  EXPECT_DOUBLE_EQ(c.signed_volume_m3, 8.0);
  EXPECT_DOUBLE_EQ(c.surface_area_m2, 24.0);
  EXPECT_LT(c.max_normal_error, 1e-6);
  EXPECT_DOUBLE_EQ(mesh::roof_projected_area_m2(cube(2.0)), 4.0);
}

TEST(MeshChecks, MissingFaceGivesBoundaryEdges) {
  model::Mesh m = cube(1.0);
  m.indices.resize(m.indices.size() - 6);
  const mesh::MeshCheck c = mesh::check_mesh(m);
  EXPECT_FALSE(c.closed());
  EXPECT_EQ(c.boundary_edges, 4u);
}

TEST(MeshChecks, FlippedTriangleIsInconsistentAndNegativeVolumeWhenAllFlipped) {
  model::Mesh m = cube(1.0);
  std::swap(m.indices[1], m.indices[2]);
  mesh::MeshCheck c = mesh::check_mesh(m);
  EXPECT_FALSE(c.closed());
  EXPECT_EQ(c.inconsistent_edges, 3u);
  EXPECT_GT(c.max_normal_error, 3.0);
  for (std::size_t t = 0; t < m.indices.size(); t += 3) std::swap(m.indices[t + 1], m.indices[t + 2]);
  c = mesh::check_mesh(m);
  EXPECT_LT(c.signed_volume_m3, 0.0);
}

TEST(MeshChecks, WeldingToleranceJoinsNearlyEqualPositions) {
  model::Mesh m = cube(1.0);
  for (std::size_t i = 0; i < m.positions_m.size(); ++i)
    m.positions_m[i] += Eigen::Vector3d(3e-8, -2e-8, 1e-8) * static_cast<double>(i % 3);
  EXPECT_TRUE(mesh::check_mesh(m, 1e-6).closed());
  EXPECT_FALSE(mesh::check_mesh(m, 1e-9).closed());
}

TEST(MeshChecks, ExtraTriangleOnAnEdgeIsNonManifoldAndNaNIsCounted) {
  model::Mesh m = cube(1.0);
  m.positions_m.emplace_back(0.5, -1.0, 0.5);
  m.normals.emplace_back(0.0f, -1.0f, 0.0f);
  m.uvs_m.emplace_back(0.0f, 0.0f);
  const auto extra = static_cast<std::uint32_t>(m.positions_m.size() - 1);
  m.indices.insert(m.indices.end(), {0, 1, extra});  // on the cube's bottom front edge
  mesh::MeshCheck c = mesh::check_mesh(m);
  EXPECT_EQ(c.non_manifold_edges, 1u);
  EXPECT_FALSE(c.closed());
  m = cube(1.0);
  m.normals[3].x() = std::numeric_limits<float>::quiet_NaN();
  c = mesh::check_mesh(m);
  EXPECT_EQ(c.non_finite_values, 1u);
  EXPECT_FALSE(c.closed());
}

TEST(MeshChecks, CollapsedTriangleIsDegenerate) {
  model::Mesh m = cube(1.0);
  m.indices.insert(m.indices.end(), {0, 0, 1});
  EXPECT_EQ(mesh::check_mesh(m).degenerate_triangles, 1u);
}

} // namespace
} // namespace ave::world
