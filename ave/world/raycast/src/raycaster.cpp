#include "ave/world/raycast/raycaster.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace ave::world::raycast {
namespace {

constexpr std::size_t kBins = 16;
// Beyond this depth the SAH gives way to median splits, so the traversal stack stays bounded
// (depth <= kSahMaxDepth + log2(triangles)) even for pathological geometry.
constexpr std::size_t kSahMaxDepth = 40;
constexpr std::size_t kStackSize = 128;
// Barycentric slack so that a ray through a shared edge hits one of its triangles instead of
// leaking between them through rounding.
constexpr double kEdgeSlack = 1e-10;
// |cos| between the ray and a face's plane below which the ray counts as parallel to it.
constexpr double kParallelCos = 1e-12;

struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  void grow(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void grow(const Box& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  bool empty() const { return !(lo.x() <= hi.x()); }
  double half_area() const {
    if (empty()) return 0.0;
    const Eigen::Vector3d e = hi - lo;
    return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
  }
};

bool finite(const Eigen::Vector3d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

Eigen::Vector3d checked_direction(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  if (!finite(origin)) throw std::invalid_argument("ray origin is not finite");
  const double n = direction.norm();
  if (!(n > 0.0) || !std::isfinite(n)) throw std::invalid_argument("ray direction is zero or not finite");
  return direction / n;
}

// Entry distance of the ray into the node's box within [t_min, t_max], or +inf when it misses.
// A 0·inf NaN (origin on a slab plane, direction parallel to it) is ignored by the argument order
// of std::max/std::min, which keeps the test conservative.
inline double enter_box(const double lo[3], const double hi[3], const Eigen::Vector3d& o, const Eigen::Vector3d& inv,
                        double t_min, double t_max) {
  for (int a = 0; a < 3; ++a) {
    double t0 = (lo[a] - o[a]) * inv[a];
    double t1 = (hi[a] - o[a]) * inv[a];
    if (inv[a] < 0.0) std::swap(t0, t1);
    t_min = std::max(t_min, t0);
    t_max = std::min(t_max, t1);
  }
  return t_min <= t_max ? t_min : std::numeric_limits<double>::infinity();
}

} // namespace

std::string_view to_string(SurfaceKind kind) {
  switch (kind) {
  case SurfaceKind::terrain: return "terrain";
  case SurfaceKind::ground_plane: return "ground_plane";
  case SurfaceKind::building_wall: return "building_wall";
  case SurfaceKind::building_roof: return "building_roof";
  case SurfaceKind::building_floor: return "building_floor";
  }
  return "unknown";
}

struct WorldRaycaster::BuildScratch {
  std::vector<Eigen::Vector3d> centroids;  // by original triangle index
  std::vector<Box> boxes;                  // by original triangle index
  std::vector<std::uint32_t> order;        // the BVH's triangle order
};

WorldRaycaster::WorldRaycaster(const model::WorldModel& world, const RaycastOptions& options) : options_(options) {
  if (options_.max_leaf_triangles == 0) options_.max_leaf_triangles = 1;
  if (world.terrain) add_mesh(*world.terrain, true, -1);
  for (const model::BuiltBuilding& b : world.buildings) {
    for (const model::BuiltVolume& v : b.volumes) {
      owners_.push_back(Owner{b.id, v.id});
      add_mesh(v.mesh, false, static_cast<std::int32_t>(owners_.size() - 1));
    }
  }
  build();
}

WorldRaycaster WorldRaycaster::ground_plane(double z0_m) {
  if (!std::isfinite(z0_m)) throw std::invalid_argument("ground plane height is not finite");
  WorldRaycaster r;
  r.options_.ground_plane_z_m = z0_m;
  return r;
}

void WorldRaycaster::add_mesh(const model::Mesh& mesh, bool terrain, std::int32_t owner) {
  const std::size_t nv = mesh.positions_m.size();
  for (std::size_t i = 0; i + 2 < mesh.indices.size(); i += 3) {
    const std::uint32_t ia = mesh.indices[i], ib = mesh.indices[i + 1], ic = mesh.indices[i + 2];
    if (ia >= nv || ib >= nv || ic >= nv) {
      ++stats_.degenerate_skipped;
      continue;
    }
    Triangle t;
    t.v0 = mesh.positions_m[ia];
    t.e1 = mesh.positions_m[ib] - t.v0;
    t.e2 = mesh.positions_m[ic] - t.v0;
    const Eigen::Vector3d n = t.e1.cross(t.e2);
    t.area2 = n.norm();
    if (!finite(t.v0) || !finite(t.e1) || !finite(t.e2) || !(t.area2 > 0.0) || !std::isfinite(t.area2)) {
      ++stats_.degenerate_skipped;
      continue;
    }
    t.normal = n / t.area2;
    t.owner = owner;
    if (terrain) {
      // The terrain is a height field: its surface faces up whatever the winding.
      if (t.normal.z() < 0.0) t.normal = -t.normal;
      t.kind = SurfaceKind::terrain;
    } else if (t.normal.z() > options_.wall_max_abs_normal_z) {
      t.kind = SurfaceKind::building_roof;
    } else if (t.normal.z() < -options_.wall_max_abs_normal_z) {
      t.kind = SurfaceKind::building_floor;
    } else {
      t.kind = SurfaceKind::building_wall;
    }
    triangles_.push_back(t);
  }
}

void WorldRaycaster::build() {
  stats_.triangles = triangles_.size();
  if (triangles_.empty()) return;
  if (triangles_.size() > std::numeric_limits<std::uint32_t>::max() / 2)
    throw std::length_error("raycaster: more triangles than 32-bit node indices can address");
  BuildScratch scratch;
  const std::size_t n = triangles_.size();
  scratch.centroids.resize(n);
  scratch.boxes.resize(n);
  scratch.order.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Triangle& t = triangles_[i];
    Box b;
    b.grow(t.v0);
    b.grow(Eigen::Vector3d(t.v0 + t.e1));
    b.grow(Eigen::Vector3d(t.v0 + t.e2));
    scratch.boxes[i] = b;
    scratch.centroids[i] = 0.5 * (b.lo + b.hi);
    scratch.order[i] = static_cast<std::uint32_t>(i);
  }
  nodes_.reserve(2 * n);
  nodes_.push_back(Node{});
  build_node(0, 0, static_cast<std::uint32_t>(n), 1, scratch);
  std::vector<Triangle> ordered;
  ordered.reserve(n);
  for (const std::uint32_t i : scratch.order) ordered.push_back(triangles_[i]);
  triangles_ = std::move(ordered);
  stats_.nodes = nodes_.size();
}

void WorldRaycaster::build_node(std::uint32_t node, std::uint32_t begin, std::uint32_t end, std::size_t depth,
                                BuildScratch& s) {
  stats_.max_depth = std::max(stats_.max_depth, depth);
  Box bounds, cbounds;
  for (std::uint32_t i = begin; i < end; ++i) {
    bounds.grow(s.boxes[s.order[i]]);
    cbounds.grow(s.centroids[s.order[i]]);
  }
  for (int a = 0; a < 3; ++a) {
    nodes_[node].lo[a] = bounds.lo[a];
    nodes_[node].hi[a] = bounds.hi[a];
  }
  const std::uint32_t count = end - begin;
  auto make_leaf = [&] {
    nodes_[node].first = begin;
    nodes_[node].count = count;
  };
  if (count <= options_.max_leaf_triangles) return make_leaf();

  const Eigen::Vector3d extent = cbounds.hi - cbounds.lo;
  std::uint32_t mid = begin;
  bool split = false;
  if (depth < kSahMaxDepth) {
    // Binned SAH over all three axes.
    double best_cost = std::numeric_limits<double>::infinity();
    int best_axis = -1;
    std::size_t best_bin = 0;
    for (int a = 0; a < 3; ++a) {
      if (!(extent[a] > 0.0)) continue;
      std::array<Box, kBins> bin_box;
      std::array<std::uint32_t, kBins> bin_count{};
      const double scale = static_cast<double>(kBins) / extent[a];
      for (std::uint32_t i = begin; i < end; ++i) {
        const std::uint32_t t = s.order[i];
        auto b = static_cast<std::size_t>((s.centroids[t][a] - cbounds.lo[a]) * scale);
        b = std::min(b, kBins - 1);
        bin_box[b].grow(s.boxes[t]);
        ++bin_count[b];
      }
      std::array<double, kBins> right_cost{};
      Box acc;
      std::uint32_t acc_n = 0;
      for (std::size_t b = kBins - 1; b > 0; --b) {
        acc.grow(bin_box[b]);
        acc_n += bin_count[b];
        right_cost[b] = acc.half_area() * acc_n;
      }
      acc = Box{};
      acc_n = 0;
      for (std::size_t b = 0; b + 1 < kBins; ++b) {
        acc.grow(bin_box[b]);
        acc_n += bin_count[b];
        const double cost = acc.half_area() * acc_n + right_cost[b + 1];
        if (acc_n > 0 && acc_n < count && cost < best_cost) {
          best_cost = cost;
          best_axis = a;
          best_bin = b;
        }
      }
    }
    // Traversal of a box costs about as much as a triangle test; stop when splitting does not pay.
    const double leaf_cost = bounds.half_area() * count;
    if (best_axis >= 0 && !(best_cost >= leaf_cost && count <= 4 * options_.max_leaf_triangles)) {
      const double scale = static_cast<double>(kBins) / extent[best_axis];
      const double lo = cbounds.lo[best_axis];
      auto* it = std::partition(s.order.data() + begin, s.order.data() + end, [&](std::uint32_t t) {
        const auto b = std::min(static_cast<std::size_t>((s.centroids[t][best_axis] - lo) * scale), kBins - 1);
        return b <= best_bin;
      });
      mid = static_cast<std::uint32_t>(it - s.order.data());
      split = mid > begin && mid < end;
    } else if (best_axis >= 0) {
      return make_leaf();
    }
  }
  if (!split) {
    // Median split along the widest axis (also when all centroids coincide: split by index).
    int axis = 0;
    extent.maxCoeff(&axis);
    mid = begin + count / 2;
    std::nth_element(s.order.data() + begin, s.order.data() + mid, s.order.data() + end,
                     [&](std::uint32_t x, std::uint32_t y) { return s.centroids[x][axis] < s.centroids[y][axis]; });
  }
  const auto left = static_cast<std::uint32_t>(nodes_.size());
  nodes_.push_back(Node{});
  nodes_.push_back(Node{});
  nodes_[node].first = left;
  nodes_[node].count = 0;
  build_node(left, begin, mid, depth + 1, s);
  build_node(left + 1, mid, end, depth + 1, s);
}

bool WorldRaycaster::intersect(const Triangle& tri, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                               double t_max, double& t) const {
  // Möller–Trumbore.
  const Eigen::Vector3d p = d.cross(tri.e2);
  const double det = tri.e1.dot(p);
  if (std::abs(det) <= kParallelCos * tri.area2) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d sv = o - tri.v0;
  const double u = sv.dot(p) * inv;
  if (u < -kEdgeSlack || u > 1.0 + kEdgeSlack) return false;
  const Eigen::Vector3d q = sv.cross(tri.e1);
  const double v = d.dot(q) * inv;
  if (v < -kEdgeSlack || u + v > 1.0 + kEdgeSlack) return false;
  const double tt = tri.e2.dot(q) * inv;
  if (!(tt > t_min && tt <= t_max)) return false;
  t = tt;
  return true;
}

template <bool AnyHit>
bool WorldRaycaster::traverse(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double& t_max,
                              std::uint32_t& best) const {
  if (nodes_.empty()) return false;
  const Eigen::Vector3d inv(1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z());
  std::array<std::uint32_t, kStackSize> stack{};
  std::size_t top = 0;
  bool found = false;
  if (enter_box(nodes_[0].lo, nodes_[0].hi, o, inv, t_min, t_max) == std::numeric_limits<double>::infinity())
    return false;
  std::uint32_t current = 0;
  for (;;) {
    const Node& n = nodes_[current];
    if (n.count > 0) {
      for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
        double t = 0.0;
        if (intersect(triangles_[i], o, d, t_min, t_max, t)) {
          t_max = t;
          best = i;
          found = true;
          if constexpr (AnyHit) return true;
        }
      }
    } else {
      const std::uint32_t l = n.first, r = n.first + 1;
      const double tl = enter_box(nodes_[l].lo, nodes_[l].hi, o, inv, t_min, t_max);
      const double tr = enter_box(nodes_[r].lo, nodes_[r].hi, o, inv, t_min, t_max);
      const bool hl = tl != std::numeric_limits<double>::infinity();
      const bool hr = tr != std::numeric_limits<double>::infinity();
      if (hl && hr) {
        // Nearer child first; the farther one waits (and is culled if a hit comes nearer).
        const bool left_first = tl <= tr;
        stack[top++] = left_first ? r : l;
        current = left_first ? l : r;
        continue;
      }
      if (hl || hr) {
        current = hl ? l : r;
        continue;
      }
    }
    // Pop the next node that the ray still reaches before the best hit.
    bool next = false;
    while (top > 0) {
      const std::uint32_t c = stack[--top];
      if (enter_box(nodes_[c].lo, nodes_[c].hi, o, inv, t_min, t_max) != std::numeric_limits<double>::infinity()) {
        current = c;
        next = true;
        break;
      }
    }
    if (!next) break;
  }
  return found;
}

RayHit WorldRaycaster::make_hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t, std::uint32_t i) const {
  const Triangle& tri = triangles_[i];
  RayHit h;
  h.distance_m = t;
  h.point_W_m = o + t * d;
  h.normal_W = tri.normal;
  h.front_face = tri.normal.dot(d) < 0.0;
  h.kind = tri.kind;
  h.triangle = i;
  if (tri.owner >= 0) {
    const Owner& w = owners_[static_cast<std::size_t>(tri.owner)];
    h.building = w.building;
    h.volume = w.volume;
  }
  return h;
}

std::optional<RayHit> WorldRaycaster::nearest(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                                              double t_max, bool brute_force) const {
  if (!(t_max > t_min)) return std::nullopt;
  double best_t = t_max;
  std::uint32_t best = 0;
  bool found = false;
  if (brute_force) {
    for (std::uint32_t i = 0; i < triangles_.size(); ++i) {
      double t = 0.0;
      if (intersect(triangles_[i], o, d, t_min, best_t, t)) {
        best_t = t;
        best = i;
        found = true;
      }
    }
  } else {
    found = traverse<false>(o, d, t_min, best_t, best);
  }
  if (options_.ground_plane_z_m && std::abs(d.z()) > kParallelCos) {
    const double t = (*options_.ground_plane_z_m - o.z()) / d.z();
    if (t > t_min && t <= best_t) {
      RayHit h;
      h.distance_m = t;
      h.point_W_m = o + t * d;
      h.point_W_m.z() = *options_.ground_plane_z_m;  // exact, not o.z + t·d.z rounded
      h.normal_W = Eigen::Vector3d::UnitZ();
      h.front_face = d.z() < 0.0;
      h.kind = SurfaceKind::ground_plane;
      return h;
    }
  }
  if (!found) return std::nullopt;
  return make_hit(o, d, best_t, best);
}

std::optional<RayHit> WorldRaycaster::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                           double max_range_m, double min_distance_m) const {
  const Eigen::Vector3d d = checked_direction(origin, direction);
  return nearest(origin, d, std::max(0.0, min_distance_m), max_range_m, false);
}

std::optional<RayHit> WorldRaycaster::cast_brute_force(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                                       double max_range_m, double min_distance_m) const {
  const Eigen::Vector3d d = checked_direction(origin, direction);
  return nearest(origin, d, std::max(0.0, min_distance_m), max_range_m, true);
}

bool WorldRaycaster::occluded(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double end_tolerance_m) const {
  if (!finite(a) || !finite(b)) throw std::invalid_argument("segment end is not finite");
  const Eigen::Vector3d ab = b - a;
  const double length = ab.norm();
  const double tol = std::max(0.0, end_tolerance_m);
  if (!(length > 2.0 * tol)) return false;
  const Eigen::Vector3d d = ab / length;
  const double t_min = tol, t_max = length - tol;
  if (options_.ground_plane_z_m && std::abs(d.z()) > kParallelCos) {
    const double t = (*options_.ground_plane_z_m - a.z()) / d.z();
    if (t > t_min && t < t_max) return true;
  }
  double t = t_max;
  std::uint32_t best = 0;
  return traverse<true>(a, d, t_min, t, best);
}

Eigen::Vector3d WorldRaycaster::bounds_min_m() const {
  if (nodes_.empty()) return Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  return Eigen::Vector3d(nodes_[0].lo[0], nodes_[0].lo[1], nodes_[0].lo[2]);
}

Eigen::Vector3d WorldRaycaster::bounds_max_m() const {
  if (nodes_.empty()) return Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  return Eigen::Vector3d(nodes_[0].hi[0], nodes_[0].hi[1], nodes_[0].hi[2]);
}

} // namespace ave::world::raycast
