#pragma once
// The built world as binary glTF 2.0 (.glb), for people and for other tools (Blender, three.js,
// CesiumJS, glTF-Validator).
//
// Axes. glTF is y-up and right-handed; the world frame W is x = east, y = north, z = up. A point
// (x, y, z) in W is written as (x, z, -y) in glTF: glTF x = east, y = up, z = south. The same
// rotation applies to normals; it has determinant +1, so triangle winding is kept.
//
// Structure (scene 0):
//   "world"      root; translation 0 (its origin is the anchor); extras:
//                  anchor {lat_deg, lon_deg, utm_zone, northern, easting_m, northing_m},
//                  frame "ENU on UTM grid, metres, z = orthometric height",
//                  gltf_axes "x = east, y = up, z = south: glTF (x, y, z) = W (x, z, -y)",
//                  attribution (also in asset.copyright)
//     "buildings"  one child per building:
//       "w123"     name = OSM id; extras {osm_id, tags {key: value}, base_z_m,
//                  parts [{osm_id, min_height_m, height_m, roof_height_m, roof_shape}]};
//                  translation = its bounding-box centre rounded to whole metres, so that the
//                  float32 vertex positions are small and keep millimetres far from the anchor.
//                  Its mesh has one primitive per volume (building:part), or two when the roof
//                  has another colour than the walls (the two share the vertex accessors and
//                  differ in indices); primitive extras {osm_id, surface}, with
//                  surface "walls", "roof" or "all".
//     "terrain"    the terrain mesh (absent without terrain or with include_terrain = false).
// Vertices: POSITION float32 metres, NORMAL float32 unit, TEXCOORD_0 float32 metres along the
// surface (no texture is referenced; a viewer tiles its own), interleaved; indices uint16 when a
// primitive has fewer than 65535 vertices, else uint32. Materials: one per distinct colour
// (building:colour, roof:colour; untagged walls, roofs and terrain get default greys), metallic 0,
// roughness 0.9, single-sided.
#include "ave/world/model/world_model.hpp"

#include <cstddef>
#include <filesystem>

namespace ave::world::files {

struct GlbWriteOptions {
  bool include_terrain = true;
};

struct GlbWriteStats {
  std::size_t nodes = 0;      // glTF nodes, including "world", "buildings" and "terrain"
  std::size_t meshes = 0;     // glTF meshes (one per building with triangles, one for terrain)
  std::size_t triangles = 0;  // all triangles written
  std::size_t bytes = 0;      // size of the .glb file
};

// Writes `world` to `out` atomically (a temporary file in the same directory, fsync, rename):
// `out` is either left as it was or holds the complete file.
// Throws ave::base::core::OutputError naming `out` when it cannot be written (directory missing, disk full,
// `out` is not a regular file, the file would exceed GLB's 4 GiB limit), and
// std::invalid_argument when a mesh is malformed (an index out of range, attribute arrays whose
// size differs from the positions', a non-finite position).
GlbWriteStats write_glb(const model::WorldModel& world, const std::filesystem::path& out,
                        const GlbWriteOptions& options = {});

} // namespace ave::world::files
