#include "ave/world/mesh/mesh_checks.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <cstdint>
#include <vector>

namespace ave::world::mesh {

namespace {

// An open-addressing map from a weld cell to the welded ids in it, in insertion order (a list
// threaded through `next`). The weld looks up 27 cells per vertex, nearly all of them empty; a
// flat table answers those from one cache line, where std::unordered_map with a vector per cell
// chased pointers and allocated per cell.
class CellTable {
public:
  static constexpr std::uint32_t kNone = 0xFFFFFFFFu;

  explicit CellTable(std::size_t max_cells) {
    std::size_t cap = 16;
    while (cap < 2 * max_cells) cap *= 2;
    slots_.resize(cap);
    mask_ = cap - 1;
  }

  // The first welded id in `cell`, or kNone.
  std::uint32_t first(const std::array<std::int64_t, 3>& cell) const {
    for (std::size_t i = hash(cell) & mask_;; i = (i + 1) & mask_) {
      const Slot& s = slots_[i];
      if (s.head == kNone) return kNone;
      if (s.cell == cell) return s.head;
    }
  }
  std::uint32_t next(std::uint32_t id) const { return next_[id]; }

  // Appends welded id `id` (the next id: ids are added in increasing order) to `cell`.
  void append(const std::array<std::int64_t, 3>& cell, std::uint32_t id) {
    if (next_.size() <= id) next_.resize(std::size_t{id} + 1, kNone);
    for (std::size_t i = hash(cell) & mask_;; i = (i + 1) & mask_) {
      Slot& s = slots_[i];
      if (s.head == kNone) {
        s.cell = cell;
        s.head = s.tail = id;
        return;
      }
      if (s.cell == cell) {
        next_[s.tail] = id;
        s.tail = id;
        return;
      }
    }
  }

private:
  struct Slot {
    std::array<std::int64_t, 3> cell{};
    std::uint32_t head = kNone;
    std::uint32_t tail = kNone;
  };
  static std::size_t hash(const std::array<std::int64_t, 3>& c) noexcept {
    std::uint64_t h = 1469598103934665603ull;
    for (std::int64_t v : c) h = (h ^ static_cast<std::uint64_t>(v)) * 1099511628211ull;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }
  std::vector<Slot> slots_;
  std::vector<std::uint32_t> next_;
  std::size_t mask_ = 0;
};

// Welds positions within `tolerance` with a hash grid of cell size `tolerance`: any two points
// within tolerance lie in the same or neighbouring cells, so a 27-cell search finds them. A point
// joins the first representative within tolerance, searching cells in (dx, dy, dz) order and
// each cell in insertion order.
std::vector<std::uint32_t> weld(const std::vector<Eigen::Vector3d>& positions, double tolerance,
                                std::size_t& distinct) {
  CellTable cells(positions.size());
  std::vector<std::uint32_t> id(positions.size());
  std::vector<std::uint32_t> representatives;  // position index of each welded id
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const Eigen::Vector3d& p = positions[i];
    if (!p.allFinite()) {
      id[i] = static_cast<std::uint32_t>(representatives.size());
      representatives.push_back(static_cast<std::uint32_t>(i));
      continue;
    }
    std::array<std::int64_t, 3> cell{};
    for (int k = 0; k < 3; ++k) cell[k] = static_cast<std::int64_t>(std::floor(p[k] / tolerance));
    bool found = false;
    for (int dx = -1; dx <= 1 && !found; ++dx)
      for (int dy = -1; dy <= 1 && !found; ++dy)
        for (int dz = -1; dz <= 1 && !found; ++dz) {
          for (std::uint32_t w = cells.first({cell[0] + dx, cell[1] + dy, cell[2] + dz}); w != CellTable::kNone;
               w = cells.next(w)) {
            if ((positions[representatives[w]] - p).norm() <= tolerance) {
              id[i] = w;
              found = true;
              break;
            }
          }
        }
    if (!found) {
      id[i] = static_cast<std::uint32_t>(representatives.size());
      representatives.push_back(static_cast<std::uint32_t>(i));
      cells.append(cell, id[i]);
    }
  }
  distinct = representatives.size();
  return id;
}

} // namespace

MeshCheck check_mesh(const model::Mesh& mesh, double weld_tolerance_m) {
  MeshCheck check;
  const std::size_t n = mesh.positions_m.size();
  check.triangles = mesh.triangle_count();
  if (mesh.indices.size() % 3 != 0) ++check.attribute_size_mismatches;
  if (mesh.normals.size() != n) ++check.attribute_size_mismatches;
  if (mesh.uvs_m.size() != n) ++check.attribute_size_mismatches;
  for (const auto& p : mesh.positions_m)
    for (int k = 0; k < 3; ++k) check.non_finite_values += std::isfinite(p[k]) ? 0 : 1;
  for (const auto& v : mesh.normals)
    for (int k = 0; k < 3; ++k) check.non_finite_values += std::isfinite(v[k]) ? 0 : 1;
  for (const auto& v : mesh.uvs_m)
    for (int k = 0; k < 2; ++k) check.non_finite_values += std::isfinite(v[k]) ? 0 : 1;

  const double tolerance = weld_tolerance_m > 0.0 ? weld_tolerance_m : 1e-6;
  const std::vector<std::uint32_t> id = weld(mesh.positions_m, tolerance, check.welded_vertices);

  // Each use of an undirected welded edge (low id << 32 | high id) with its direction: +1 for
  // low->high, -1 otherwise. Sorted afterwards, the uses of one edge are adjacent.
  struct EdgeUse {
    std::uint64_t key = 0;
    int direction = 0;
  };
  std::vector<EdgeUse> edges;
  edges.reserve(mesh.indices.size());
  const bool have_normals = mesh.normals.size() == n;
  if (!have_normals) check.max_normal_error = std::numbers::pi;
  // Volume relative to one vertex: world coordinates are far from the origin.
  const Eigen::Vector3d origin = n > 0 ? mesh.positions_m.front() : Eigen::Vector3d::Zero();

  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    std::array<std::uint32_t, 3> v{mesh.indices[t], mesh.indices[t + 1], mesh.indices[t + 2]};
    if (v[0] >= n || v[1] >= n || v[2] >= n) {
      ++check.attribute_size_mismatches;
      continue;
    }
    const Eigen::Vector3d a = mesh.positions_m[v[0]] - origin;
    const Eigen::Vector3d b = mesh.positions_m[v[1]] - origin;
    const Eigen::Vector3d c = mesh.positions_m[v[2]] - origin;
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double area = 0.5 * cross.norm();
    check.signed_volume_m3 += a.dot(b.cross(c)) / 6.0;
    if (std::isfinite(area)) check.surface_area_m2 += area;
    const std::array<std::uint32_t, 3> w{id[v[0]], id[v[1]], id[v[2]]};
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) {
      ++check.degenerate_triangles;
      continue;  // a collapsed triangle has no proper edges
    }
    if (!(area >= 1e-12)) {
      ++check.degenerate_triangles;
    } else if (have_normals) {
      const Eigen::Vector3d geometric = cross / (2.0 * area);
      for (std::uint32_t k : v) {
        // atan2 keeps small angles accurate where acos(dot) near 1 would amplify rounding.
        const Eigen::Vector3d stored = mesh.normals[k].cast<double>();
        const double angle = std::atan2(geometric.cross(stored).norm(), geometric.dot(stored));
        check.max_normal_error = std::max(check.max_normal_error, angle);
      }
    }
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t from = w[e];
      const std::uint32_t to = w[(e + 1) % 3];
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(from, to)) << 32) | std::max(from, to);
      edges.push_back({key, from < to ? 1 : -1});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const EdgeUse& a, const EdgeUse& b) { return a.key < b.key; });
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    int count = 0;
    int direction = 0;
    for (; j < edges.size() && edges[j].key == edges[i].key; ++j) {
      ++count;
      direction += edges[j].direction;
    }
    if (count == 1) ++check.boundary_edges;
    else if (count > 2) ++check.non_manifold_edges;
    else if (direction != 0) ++check.inconsistent_edges;
    i = j;
  }
  return check;
}

double roof_projected_area_m2(const model::Mesh& mesh) {
  double area = 0.0;
  const std::size_t n = mesh.positions_m.size();
  const Eigen::Vector3d origin = n > 0 ? mesh.positions_m.front() : Eigen::Vector3d::Zero();
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    if (mesh.indices[t] >= n || mesh.indices[t + 1] >= n || mesh.indices[t + 2] >= n) continue;
    const Eigen::Vector3d a = mesh.positions_m[mesh.indices[t]] - origin;
    const Eigen::Vector3d b = mesh.positions_m[mesh.indices[t + 1]] - origin;
    const Eigen::Vector3d c = mesh.positions_m[mesh.indices[t + 2]] - origin;
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double norm = cross.norm();
    if (norm > 0.0 && cross.z() / norm > 1e-6) area += 0.5 * cross.z();
  }
  return area;
}

} // namespace ave::world::mesh
