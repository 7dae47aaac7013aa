// Atlas layout for baked textures (see atlas_layout.hpp). Why one chart per triangle: the world's
// meshes are flat-shaded triangle soups with arbitrary footprints; charts per triangle need no
// face grouping, never distort (each is an isometry of its triangle) and are trivially valid. The
// cost is about half of each chart rectangle left empty, acceptable at 0.25 m texels for a town.
#include "atlas_layout.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace ave::app::render::detail {
namespace {

struct ShelfPacker {
  int width = 0;
  int x = 0, y = 0, shelf_height = 0;
  // Places a w x h rectangle; returns false when it would exceed max_height.
  bool place(int w, int h, int max_height, int& out_x, int& out_y) {
    if (x + w > width) {
      y += shelf_height;
      x = 0;
      shelf_height = 0;
    }
    if (y + h > max_height) return false;
    out_x = x;
    out_y = y;
    x += w;
    shelf_height = std::max(shelf_height, h);
    return true;
  }
  int used_height() const { return y + shelf_height; }
};

// The triangle in its own plane: longest edge along +x from the origin, third corner at y >= 0.
std::array<Eigen::Vector2d, 3> flatten(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const std::array<Eigen::Vector3d, 3> p{a, b, c};
  int start = 0;
  double longest = -1;
  for (int i = 0; i < 3; ++i) {
    const double len = (p[(i + 1) % 3] - p[i]).norm();
    if (len > longest) longest = len, start = i;
  }
  const Eigen::Vector3d o = p[start];
  Eigen::Vector3d e0 = p[(start + 1) % 3] - o;
  std::array<Eigen::Vector2d, 3> out;
  if (e0.norm() < 1e-12) {
    out.fill(Eigen::Vector2d::Zero());
    return out;
  }
  e0.normalize();
  const Eigen::Vector3d third = p[(start + 2) % 3] - o;
  Eigen::Vector3d e1 = third - third.dot(e0) * e0;
  e1 = e1.norm() < 1e-12 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(e1.normalized());
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d d = p[i] - o;
    out[i] = Eigen::Vector2d(d.dot(e0), d.dot(e1));
  }
  return out;
}

} // namespace

SurfaceAtlas layout_surface_atlas(const std::vector<Eigen::Vector3d>& tris, double texel_size_m, int padding,
                                  int max_side) {
  if (!(texel_size_m > 0.0) || !std::isfinite(texel_size_m))
    throw std::invalid_argument("atlas texel size must be > 0 m");
  const std::size_t n = tris.size() / 3;
  std::vector<std::array<Eigen::Vector2d, 3>> flat(n);
  for (std::size_t t = 0; t < n; ++t) flat[t] = flatten(tris[3 * t], tris[3 * t + 1], tris[3 * t + 2]);

  for (double texel = texel_size_m;; texel *= 2.0) {
    SurfaceAtlas atlas;
    atlas.texel_size_m = texel;
    atlas.corners_texel.resize(n);
    atlas.charts.resize(n);
    std::vector<std::array<int, 2>> size(n);
    double area = 0;
    int widest = 1;
    for (std::size_t t = 0; t < n; ++t) {
      Eigen::Vector2d hi(0, 0);
      for (const auto& c : flat[t]) hi = hi.cwiseMax(c / texel);
      size[t] = {static_cast<int>(std::ceil(hi.x())) + 2 * padding + 1, static_cast<int>(std::ceil(hi.y())) + 2 * padding + 1};
      area += static_cast<double>(size[t][0]) * size[t][1];
      widest = std::max(widest, size[t][0]);
    }
    const int width = std::max(widest, static_cast<int>(std::ceil(std::sqrt(area * 1.15))));
    if (width > max_side) continue;
    // Tallest first keeps shelves full.
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return size[a][1] > size[b][1]; });
    ShelfPacker packer{width};
    bool fits = true;
    for (std::size_t t : order) {
      int x = 0, y = 0;
      if (!packer.place(size[t][0], size[t][1], max_side, x, y)) {
        fits = false;
        break;
      }
      atlas.charts[t] = {x, y, size[t][0], size[t][1]};
      for (int i = 0; i < 3; ++i)
        atlas.corners_texel[t][static_cast<std::size_t>(i)] =
            Eigen::Vector2d(x + padding + 0.5, y + padding + 0.5) + flat[t][static_cast<std::size_t>(i)] / texel;
    }
    if (!fits) continue;
    atlas.width = width;
    atlas.height = std::max(1, packer.used_height());
    return atlas;
  }
}

std::vector<PagePlacement> pack_into_pages(const std::vector<std::array<int, 2>>& sizes, int page_size, int& page_count) {
  std::vector<std::size_t> order(sizes.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return sizes[a][1] > sizes[b][1]; });
  std::vector<PagePlacement> out(sizes.size());
  page_count = sizes.empty() ? 0 : 1;
  ShelfPacker packer{page_size};
  for (std::size_t i : order) {
    if (sizes[i][0] > page_size || sizes[i][1] > page_size)
      throw std::invalid_argument("pack_into_pages: rectangle larger than a page");
    int x = 0, y = 0;
    if (!packer.place(sizes[i][0], sizes[i][1], page_size, x, y)) {
      ++page_count;
      packer = ShelfPacker{page_size};
      packer.place(sizes[i][0], sizes[i][1], page_size, x, y);
    }
    out[i] = {page_count - 1, x, y};
  }
  return out;
}

} // namespace ave::app::render::detail
