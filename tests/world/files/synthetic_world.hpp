#pragma once
// A small world built in code for the export tests: what each part of it should export to is
// known exactly, so the tests can check counts, names and bounds.
#include "ave/world/model/world_model.hpp"

namespace ave::world::test {

// An axis-aligned box [lo, hi] in W: 6 faces, 24 vertices, 12 triangles, flat-shaded, wound
// counter-clockwise seen from outside. Without its top face when `open_top` (10 triangles).
model::Mesh box_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, bool open_top = false);

// A pyramid roof over the rectangle [lo.xy, hi.xy] at height lo.z with its apex `height_m` above
// the centre: 4 triangles.
model::Mesh pyramid_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double height_m);

// A regular grid of `n` × `n` vertices, `spacing_m` apart, centred on the anchor, gently sloped:
// 2 (n-1)^2 triangles.
model::Mesh terrain_grid(int n, double spacing_m);

// Two buildings and a terrain:
//   w100  one volume (w100): a box x 10..20, y 30..45, z 50..60, untagged colours (12 triangles)
//   r200  two parts:
//         w201 a box x 100..120, y -20..0, z 52..58, building:colour (200,30,30),
//              roof:colour (50,50,50) (12 triangles: 10 walls + bottom, 2 roof)
//         w202 an open box x 105..115, y -15..-5, z 58..75 under a 5 m pyramid roof, building:colour
//              (30,30,200) (10 + 4 triangles; the 4 roof triangles take the default roof colour)
//   terrain 11 × 11 grid, 20 m spacing (200 triangles)
model::WorldModel synthetic_world();

inline constexpr std::size_t kSyntheticBuildingTriangles = 12 + 12 + 14;
inline constexpr std::size_t kSyntheticTerrainTriangles = 200;

} // namespace ave::world::test
