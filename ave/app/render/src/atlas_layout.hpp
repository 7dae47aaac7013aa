#pragma once
// GL-free layout of baked surface textures. Each surface (one building, or the terrain) gets its
// own rectangular atlas: one chart per triangle (the triangle laid flat in its own plane, its
// longest edge along the atlas x axis, at `texel_size_m` metres per texel, with `padding_texels`
// of free space around it), charts shelf-packed into the surface's rectangle. Surfaces are then
// shelf-packed into square pages (the layers of the GPU texture arrays).
#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

namespace ave::app::render::detail {

struct ChartRect {
  int x = 0, y = 0, width = 0, height = 0;  // texels, in the surface atlas
};

struct SurfaceAtlas {
  int width = 0, height = 0;    // texels
  double texel_size_m = 0.25;   // may be larger than asked when the surface would not fit a page
  // Per triangle: its corners in texel coordinates of the surface atlas (texel centres at .5), and
  // its chart (the triangle's rectangle including padding).
  std::vector<std::array<Eigen::Vector2d, 3>> corners_texel;
  std::vector<ChartRect> charts;
};

// `triangles_W_m`: three corners per triangle, metres. The texel size is doubled until the atlas
// fits within max_side_texels on both sides. Throws std::invalid_argument for texel_size_m <= 0.
SurfaceAtlas layout_surface_atlas(const std::vector<Eigen::Vector3d>& triangles_W_m, double texel_size_m,
                                  int padding_texels, int max_side_texels);

struct PagePlacement {
  int page = 0, x = 0, y = 0;  // texels
};

// Shelf-packs rectangles (width, height, each <= page_size) into square pages; returns one
// placement per rectangle and the number of pages used in `page_count`.
std::vector<PagePlacement> pack_into_pages(const std::vector<std::array<int, 2>>& sizes, int page_size,
                                           int& page_count);

} // namespace ave::app::render::detail
