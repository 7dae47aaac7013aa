#pragma once
// Geometric and topological checks of triangle meshes, for tests and the world build report.
#include "ave/world/model/geometry.hpp"

#include <cstddef>

namespace ave::world::mesh {

struct MeshCheck {
  std::size_t triangles = 0;
  std::size_t welded_vertices = 0;        // distinct positions after welding
  std::size_t boundary_edges = 0;         // welded edges used by one triangle
  std::size_t non_manifold_edges = 0;     // welded edges used by three or more triangles
  std::size_t inconsistent_edges = 0;     // edges used twice in the same direction (flipped face)
  std::size_t degenerate_triangles = 0;   // area below 1e-12 m² or two corners welded together
  std::size_t non_finite_values = 0;      // NaN/inf components in positions, normals and uvs
  std::size_t attribute_size_mismatches = 0;  // normals/uvs arrays not matching positions, bad indices
  double signed_volume_m3 = 0.0;          // positive when the triangles face outwards
  double surface_area_m2 = 0.0;
  // Largest angle (rad) between a vertex normal and its triangle's geometric normal; pi when
  // normals are missing. Meaningful for flat-shaded meshes.
  double max_normal_error = 0.0;

  // Every welded edge is shared by exactly two triangles with opposite directions, and all
  // values are finite: the mesh bounds a volume and its orientation is consistent.
  bool closed() const {
    return boundary_edges == 0 && non_manifold_edges == 0 && inconsistent_edges == 0 &&
           non_finite_values == 0 && attribute_size_mismatches == 0;
  }
};

// Checks `mesh` after welding positions closer than weld_tolerance_m (> 0, metres).
MeshCheck check_mesh(const model::Mesh& mesh, double weld_tolerance_m = 1e-6);

// Area (m²) of the triangles whose unit geometric normal has z > 1e-6, projected onto the
// xy plane: for a flat-roofed volume, the roof's footprint area.
double roof_projected_area_m2(const model::Mesh& mesh);

} // namespace ave::world::mesh
