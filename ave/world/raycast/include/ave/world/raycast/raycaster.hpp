#pragma once
// Ray casting against the built world: a bounding volume hierarchy (binned SAH) over every
// triangle of a WorldModel's terrain and building meshes, optionally closed below by an infinite
// ground plane z = z0 (for calibrated scenes without a world mesh, e.g. PETS 2009).
//
// Used to place detections (a foot point's ray → where it meets the ground) and to decide
// visibility (is the segment camera → point blocked?). All coordinates are in the world frame W
// (CONVENTIONS.md: x east, y grid north, z up, metres, double precision).
#include "ave/world/model/osm_id.hpp"
#include "ave/world/model/world_model.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

namespace ave::world::raycast {

// What a ray hit. Building triangles are classed by their outward normal n (unit, W):
//   building_roof  n.z >  wall_max_abs_normal_z   (faces up: flat and pitched roofs)
//   building_wall  |n.z| <= wall_max_abs_normal_z (near-vertical faces)
//   building_floor n.z < -wall_max_abs_normal_z   (faces down: a floor, or the underside of a
//                                                  building:part with min_height)
// Terrain triangles are terrain whatever their slope; the plane is ground_plane.
enum class SurfaceKind : std::uint8_t { terrain, ground_plane, building_wall, building_roof, building_floor };

std::string_view to_string(SurfaceKind kind);
inline bool is_building(SurfaceKind kind) {
  return kind == SurfaceKind::building_wall || kind == SurfaceKind::building_roof ||
         kind == SurfaceKind::building_floor;
}

struct RayHit {
  double distance_m = 0.0;                     // along the unit direction, > 0
  Eigen::Vector3d point_W_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();  // unit, the surface's outward (up for ground) normal
  bool front_face = true;                      // false: the ray met the surface from behind (e.g. from inside a building)
  SurfaceKind kind = SurfaceKind::terrain;
  std::optional<model::OsmId> building;               // the BuiltBuilding, for building_* kinds
  std::optional<model::OsmId> volume;                 // its BuiltVolume (building:part or the outline itself)
  std::uint32_t triangle = 0;                  // the raycaster's own (BVH-ordered) triangle index; 0 for the plane
};

struct RaycastOptions {
  // Building faces whose |normal z| is at most this are walls (0.25: within ~14.5° of vertical).
  double wall_max_abs_normal_z = 0.25;
  // Infinite plane z = ground_plane_z_m under (or instead of) the meshes; none by default.
  std::optional<double> ground_plane_z_m;
  // Triangles per BVH leaf at most (the SAH may stop earlier), >= 1.
  std::size_t max_leaf_triangles = 4;
};

struct RaycasterStats {
  std::size_t triangles = 0;           // usable triangles indexed
  std::size_t degenerate_skipped = 0;  // zero-area or non-finite triangles left out
  std::size_t nodes = 0;
  std::size_t max_depth = 0;
};

// Immutable after construction; cast() and occluded() are const and safe to call from many
// threads at once.
class WorldRaycaster {
public:
  // Indexes the terrain (if any) and every volume mesh of every building. Degenerate triangles
  // (zero area, non-finite vertices) and out-of-range indices are skipped and counted, never fatal.
  explicit WorldRaycaster(const model::WorldModel& world, const RaycastOptions& options = {});
  // Only the infinite plane z = z0_m (no meshes).
  static WorldRaycaster ground_plane(double z0_m);

  // Nearest hit along origin + t·direction for t in (min_distance_m, max_range_m]; the direction
  // need not be unit (it is normalised; distances are metres). nullopt when nothing is hit,
  // including rays parallel to a face or to the plane. Throws std::invalid_argument for a zero or
  // non-finite direction or non-finite origin.
  std::optional<RayHit> cast(const Eigen::Vector3d& origin_W_m, const Eigen::Vector3d& direction_W,
                             double max_range_m = std::numeric_limits<double>::infinity(),
                             double min_distance_m = 0.0) const;

  // True when a surface lies on the segment a → b strictly between its ends, ignoring
  // end_tolerance_m at each end (so a point lying on the ground or a wall does not hide itself).
  // Any hit ends the search (faster than cast). A segment shorter than twice the tolerance is
  // never occluded. Throws std::invalid_argument for a non-finite end.
  bool occluded(const Eigen::Vector3d& a_W_m, const Eigen::Vector3d& b_W_m, double end_tolerance_m = 0.01) const;
  bool visible(const Eigen::Vector3d& a_W_m, const Eigen::Vector3d& b_W_m, double end_tolerance_m = 0.01) const {
    return !occluded(a_W_m, b_W_m, end_tolerance_m);
  }

  const RaycasterStats& stats() const { return stats_; }
  const RaycastOptions& options() const { return options_; }
  // Bounds of the indexed triangles (empty box when none).
  Eigen::Vector3d bounds_min_m() const;
  Eigen::Vector3d bounds_max_m() const;

  // The nearest hit by testing every triangle, for tests and benchmarks of the BVH.
  std::optional<RayHit> cast_brute_force(const Eigen::Vector3d& origin_W_m, const Eigen::Vector3d& direction_W,
                                         double max_range_m = std::numeric_limits<double>::infinity(),
                                         double min_distance_m = 0.0) const;

private:
  struct Triangle {
    Eigen::Vector3d v0, e1, e2;  // v1 = v0 + e1, v2 = v0 + e2
    Eigen::Vector3d normal;      // unit, outward (terrain: up)
    double area2 = 0.0;          // |e1 × e2|, for the relative parallel test
    SurfaceKind kind = SurfaceKind::terrain;
    std::int32_t owner = -1;     // index into owners_, -1 for terrain
  };
  struct Owner {
    model::OsmId building, volume;
  };
  struct Node {
    double lo[3], hi[3];
    std::uint32_t first = 0;  // leaf: first triangle; inner: index of the left child (right = first + 1)
    std::uint32_t count = 0;  // triangles in a leaf; 0 for an inner node
  };
  struct BuildScratch;

  WorldRaycaster() = default;
  void add_mesh(const model::Mesh& mesh, bool terrain, std::int32_t owner);
  void build();
  void build_node(std::uint32_t node, std::uint32_t begin, std::uint32_t end, std::size_t depth, BuildScratch& scratch);
  template <bool AnyHit>
  bool traverse(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double& t_max,
                std::uint32_t& best) const;
  bool intersect(const Triangle& tri, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                 double t_max, double& t) const;
  RayHit make_hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t, std::uint32_t tri) const;
  std::optional<RayHit> nearest(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                                bool brute_force) const;

  RaycastOptions options_;
  std::vector<Triangle> triangles_;
  std::vector<Owner> owners_;
  std::vector<Node> nodes_;
  RaycasterStats stats_;
};

} // namespace ave::world::raycast
