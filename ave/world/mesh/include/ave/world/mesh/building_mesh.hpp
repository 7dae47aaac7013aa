#pragma once
// Closed triangle meshes of building volumes (walls, roof, floor) from a footprint and a
// BuildingShape (Simple 3D Buildings).
#include "ave/world/model/building_shape.hpp"
#include "ave/world/model/geometry.hpp"
#include "ave/world/mesh/polygon_ops.hpp"

#include <string>

namespace ave::world::mesh {

struct VolumeMeshOptions {
  // Meridian convergence γ (rad) of the world frame at the building: roof:direction is a
  // true-north bearing, and bearing_grid = bearing_true - γ.
  double grid_convergence_rad = 0.0;
  // Curved roofs (dome, onion, round) are approximated by this many segments from the eaves to
  // the top; >= 1.
  int curve_segments = 8;
  // Crease lines and the footprint are noded by snap rounding on this grid (metres, > 0), so that
  // near-coincident crease points merge instead of leaving slivers. Flat roofs are not snapped.
  // Larger than check_mesh's default weld tolerance, so distinct snapped points never weld.
  double snap_grid_m = 1e-5;
};

// How build_volume_mesh went.
struct VolumeMeshOutcome {
  enum Kind { built, adjusted, skipped } kind = built;
  // adjusted: "roof_taller_than_volume" (roof height clamped to the volume), "roof_below_floor"
  // (min_height above the eaves: the roof starts at the floor);
  // skipped: "nan_coordinate", "non_finite_height", "non_positive_height", "degenerate_footprint",
  // "geos_error".
  std::string reason;
};

// One closed volume of a building or building:part:
//   floor at ground_z_m + shape.min_height_m, walls up to the eaves at
//   ground_z_m + shape.height_m - shape.roof_height_m, roof up to ground_z_m + shape.height_m,
// with the roof shaped by shape.roof_shape, roof_direction_rad and roof_orientation. Roof
// heights stay within [eaves, top]; on footprints other than rectangles (or convex ones for
// pyramidal/cone/dome/onion) the eaves follow the roof surface where it meets the walls.
// `footprint` is a valid polygon in the world frame (from make_valid), metres.
// Returns the mesh in the world frame: flat-shaded, counter-clockwise triangles seen from
// outside with outward normals, every edge shared by two triangles once positions are welded;
// wall uvs in metres (u along the wall ring, v up from the floor), roof and floor uvs = (x, y).
// Input that gives no volume returns an empty mesh and says why in `outcome` (may be null).
model::Mesh build_volume_mesh(const GeosContext& context, const model::Polygon2& footprint, const model::BuildingShape& shape,
                       double ground_z_m, const VolumeMeshOptions& options = {},
                       VolumeMeshOutcome* outcome = nullptr);

} // namespace ave::world::mesh
