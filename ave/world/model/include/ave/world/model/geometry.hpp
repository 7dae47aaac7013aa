#pragma once
// Plain geometry value types of the world model. All coordinates are in the world frame W
// (CONVENTIONS.md): x = east (UTM grid), y = north (UTM grid), z = up, metres, relative to the
// world's anchor; z is the orthometric (EGM96, above mean sea level) height in metres.
#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace ave::world::model {

// A closed ring in the horizontal plane; the closing point is NOT repeated.
// Outer rings are counter-clockwise, inner rings (holes) clockwise, once normalised.
struct Ring2 {
  std::vector<Eigen::Vector2d> points_m;
};

struct Polygon2 {
  Ring2 outer;
  std::vector<Ring2> holes;
};

using MultiPolygon2 = std::vector<Polygon2>;

// A triangle mesh with per-vertex attributes. Vertices are not shared between faces of
// different orientation (flat shading); `indices` holds three entries per triangle,
// counter-clockwise seen from outside, so the right-hand normal points out.
struct Mesh {
  std::vector<Eigen::Vector3d> positions_m;  // world frame W, metres
  std::vector<Eigen::Vector3f> normals;      // unit, world frame W
  std::vector<Eigen::Vector2f> uvs_m;        // texture coordinates in metres along the surface
  std::vector<std::uint32_t> indices;

  std::size_t triangle_count() const { return indices.size() / 3; }
  void append(const Mesh& other);
};

} // namespace ave::world::model
