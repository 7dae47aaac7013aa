// The terrain grid as a triangle mesh.
#include "ave/world/terrain/terrain.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace ave::world::terrain {

model::Mesh terrain_mesh(const TerrainGrid& g) {
  model::Mesh mesh;
  if (g.nx < 2 || g.ny < 2) return mesh;
  const auto idx = [&](int i, int j) { return static_cast<std::size_t>(j) * g.nx + i; };
  const auto has = [&](int i, int j) { return !std::isnan(g.at(i, j)); };
  const auto cell_ok = [&](int i, int j) { return has(i, j) && has(i + 1, j) && has(i, j + 1) && has(i + 1, j + 1); };

  // Only samples that belong to a complete cell become vertices, so no vertex dangles.
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> vertex(static_cast<std::size_t>(g.nx) * g.ny, kNone);
  std::size_t cells = 0;
  for (int j = 0; j + 1 < g.ny; ++j)
    for (int i = 0; i + 1 < g.nx; ++i) {
      if (!cell_ok(i, j)) continue;
      ++cells;
      for (const auto& [di, dj] : {std::pair{0, 0}, {1, 0}, {0, 1}, {1, 1}}) vertex[idx(i + di, j + dj)] = 0;
    }
  if (cells == 0) return mesh;

  // Central differences where both neighbours have data, one-sided otherwise, so slopes at the
  // edge of the data are not pulled towards flat.
  const auto slope = [&](int i, int j, int di, int dj) {
    const bool back = i - di >= 0 && j - dj >= 0 && has(i - di, j - dj);
    const bool fwd = i + di < g.nx && j + dj < g.ny && has(i + di, j + dj);
    const double h = g.at(i, j);
    if (back && fwd) return (g.at(i + di, j + dj) - g.at(i - di, j - dj)) / (2.0 * g.spacing_m);
    if (fwd) return (g.at(i + di, j + dj) - h) / g.spacing_m;
    if (back) return (h - g.at(i - di, j - dj)) / g.spacing_m;
    return 0.0;
  };

  std::size_t count = 0;
  for (const std::uint32_t v : vertex) count += v != kNone ? 1 : 0;
  if (count > std::numeric_limits<std::uint32_t>::max())
    throw std::length_error("terrain mesh: more vertices than 32-bit indices can address");
  mesh.positions_m.reserve(count);
  mesh.normals.reserve(count);
  mesh.uvs_m.reserve(count);
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      if (vertex[idx(i, j)] == kNone) continue;
      vertex[idx(i, j)] = static_cast<std::uint32_t>(mesh.positions_m.size());
      const Eigen::Vector2d p = g.position_m(i, j);
      mesh.positions_m.emplace_back(p.x(), p.y(), g.at(i, j));
      const Eigen::Vector3d n(-slope(i, j, 1, 0), -slope(i, j, 0, 1), 1.0);
      mesh.normals.push_back(n.normalized().cast<float>());
      mesh.uvs_m.push_back(p.cast<float>());
    }

  mesh.indices.reserve(cells * 6);
  for (int j = 0; j + 1 < g.ny; ++j)
    for (int i = 0; i + 1 < g.nx; ++i) {
      if (!cell_ok(i, j)) continue;
      const std::uint32_t a = vertex[idx(i, j)], b = vertex[idx(i + 1, j)];
      const std::uint32_t c = vertex[idx(i + 1, j + 1)], d = vertex[idx(i, j + 1)];
      // x east, y north: a-b-c and a-c-d run counter-clockwise seen from above.
      mesh.indices.insert(mesh.indices.end(), {a, b, c, a, c, d});
    }
  return mesh;
}

}  // namespace ave::world::terrain
