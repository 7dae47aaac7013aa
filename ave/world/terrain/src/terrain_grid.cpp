// Queries on a TerrainGrid: bilinear heights and the lowest terrain under a footprint.
#include "ave/world/terrain/terrain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ave::world::terrain {
namespace {

// Even-odd test over all rings, so holes (whatever their orientation) are outside.
bool inside(const model::Polygon2& poly, const Eigen::Vector2d& p) {
  bool in = false;
  auto test_ring = [&](const model::Ring2& ring) {
    const auto& pts = ring.points_m;
    for (std::size_t a = 0, b = pts.size() - 1; a < pts.size(); b = a++) {
      const Eigen::Vector2d& pa = pts[a];
      const Eigen::Vector2d& pb = pts[b];
      if ((pa.y() > p.y()) != (pb.y() > p.y())) {
        const double x_cross = pa.x() + (p.y() - pa.y()) * (pb.x() - pa.x()) / (pb.y() - pa.y());
        if (p.x() < x_cross) in = !in;
      }
    }
  };
  if (poly.outer.points_m.size() < 3) return false;
  test_ring(poly.outer);
  for (const model::Ring2& h : poly.holes)
    if (h.points_m.size() >= 3) test_ring(h);
  return in;
}

}  // namespace

std::optional<double> TerrainGrid::height_at_m(const Eigen::Vector2d& p_m) const {
  if (nx < 1 || ny < 1 || !(spacing_m > 0.0)) return std::nullopt;
  const double gx = (p_m.x() - origin_m.x()) / spacing_m;
  const double gy = (p_m.y() - origin_m.y()) / spacing_m;
  // A hair of tolerance so that points on the outer edge (computed in floating point) count as inside.
  constexpr double kEps = 1e-9;
  if (!(gx >= -kEps && gy >= -kEps && gx <= nx - 1 + kEps && gy <= ny - 1 + kEps)) return std::nullopt;
  const int i0 = std::clamp(static_cast<int>(std::floor(gx)), 0, std::max(nx - 2, 0));
  const int j0 = std::clamp(static_cast<int>(std::floor(gy)), 0, std::max(ny - 2, 0));
  const double fx = std::clamp(gx - i0, 0.0, 1.0);
  const double fy = std::clamp(gy - j0, 0.0, 1.0);
  double sum = 0.0;
  for (int dj = 0; dj <= 1; ++dj) {
    for (int di = 0; di <= 1; ++di) {
      const double w = (di != 0 ? fx : 1.0 - fx) * (dj != 0 ? fy : 1.0 - fy);
      // Samples without weight do not matter, so a point on a data edge keeps its height.
      if (w == 0.0) continue;
      const int i = std::min(i0 + di, nx - 1);
      const int j = std::min(j0 + dj, ny - 1);
      const float h = at(i, j);
      if (std::isnan(h)) return std::nullopt;
      sum += w * h;
    }
  }
  return sum;
}

std::optional<double> TerrainGrid::min_height_under_m(const model::Polygon2& footprint) const {
  if (footprint.outer.points_m.size() < 3 || nx < 1 || ny < 1 || !(spacing_m > 0.0)) return std::nullopt;
  double best = std::numeric_limits<double>::infinity();
  auto consider = [&](const Eigen::Vector2d& p) {
    if (const auto h = height_at_m(p)) best = std::min(best, *h);
  };

  // Grid samples inside the footprint.
  Eigen::Vector2d lo = footprint.outer.points_m.front();
  Eigen::Vector2d hi = lo;
  for (const auto& p : footprint.outer.points_m) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const int i_lo = std::max(0, static_cast<int>(std::ceil((lo.x() - origin_m.x()) / spacing_m)));
  const int i_hi = std::min(nx - 1, static_cast<int>(std::floor((hi.x() - origin_m.x()) / spacing_m)));
  const int j_lo = std::max(0, static_cast<int>(std::ceil((lo.y() - origin_m.y()) / spacing_m)));
  const int j_hi = std::min(ny - 1, static_cast<int>(std::floor((hi.y() - origin_m.y()) / spacing_m)));
  for (int j = j_lo; j <= j_hi; ++j)
    for (int i = i_lo; i <= i_hi; ++i) {
      const float h = at(i, j);
      if (!std::isnan(h) && inside(footprint, position_m(i, j))) best = std::min(best, static_cast<double>(h));
    }

  // The bilinear surface is linear along grid lines, so between grid samples its minimum over the
  // footprint lies on the boundary: at the ring vertices or where an edge crosses a grid line.
  auto walk_ring = [&](const model::Ring2& ring) {
    const auto& pts = ring.points_m;
    for (std::size_t a = 0; a < pts.size(); ++a) {
      const Eigen::Vector2d& p0 = pts[a];
      const Eigen::Vector2d& p1 = pts[(a + 1) % pts.size()];
      consider(p0);
      for (int axis = 0; axis < 2; ++axis) {
        const double o = origin_m[axis];
        const double c0 = (p0[axis] - o) / spacing_m;
        const double c1 = (p1[axis] - o) / spacing_m;
        if (c0 == c1) continue;
        const int n = (axis == 0 ? nx : ny);
        const int k_lo = std::max(0, static_cast<int>(std::ceil(std::min(c0, c1))));
        const int k_hi = std::min(n - 1, static_cast<int>(std::floor(std::max(c0, c1))));
        for (int k = k_lo; k <= k_hi; ++k) consider(p0 + (p1 - p0) * ((k - c0) / (c1 - c0)));
      }
    }
  };
  walk_ring(footprint.outer);
  for (const model::Ring2& h : footprint.holes) walk_ring(h);

  if (!std::isfinite(best)) return std::nullopt;
  return best;
}

}  // namespace ave::world::terrain
