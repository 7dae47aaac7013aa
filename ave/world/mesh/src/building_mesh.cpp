#include "ave/world/mesh/building_mesh.hpp"

#include <geos_c.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <utility>
#include <vector>

namespace ave::world::mesh {

namespace {

using Vec2 = Eigen::Vector2d;

// ---------------------------------------------------------------------------------------------
// Small 2D helpers. Everything below works in a local frame (world minus the footprint's first
// vertex): world coordinates are kilometres from the anchor and differences of large numbers
// lose digits. Each local point is mapped back to the world once per use with the same
// expression, so equal local points give equal world points and welding stays exact.

double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }
Vec2 left_normal(const Vec2& d) { return Vec2(-d.y(), d.x()); }

struct PointLess {
  bool operator()(const Vec2& a, const Vec2& b) const {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  }
};

std::vector<Vec2> convex_hull(std::vector<Vec2> points) {
  // Andrew's monotone chain; returns the hull counter-clockwise without collinear points.
  std::sort(points.begin(), points.end(), PointLess{});
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return points;
  std::vector<Vec2> hull(2 * points.size());
  std::size_t k = 0;
  for (const auto& p : points) {
    while (k >= 2 && cross(hull[k - 1] - hull[k - 2], p - hull[k - 2]) <= 0.0) --k;
    hull[k++] = p;
  }
  for (std::size_t i = points.size() - 1, lower = k + 1; i-- > 0;) {
    const auto& p = points[i];
    while (k >= lower && cross(hull[k - 1] - hull[k - 2], p - hull[k - 2]) <= 0.0) --k;
    hull[k++] = p;
  }
  hull.resize(k - 1);
  return hull;
}

double ring_signed_area(const std::vector<Vec2>& ring) {
  double twice = 0.0;
  for (std::size_t i = 0; i < ring.size(); ++i) twice += cross(ring[i], ring[(i + 1) % ring.size()]);
  return 0.5 * twice;
}

bool inside_ring(const std::vector<Vec2>& ring, const Vec2& p) {
  bool inside = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const Vec2& a = ring[i];
    const Vec2& b = ring[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

bool inside_polygon(const model::Polygon2& polygon, const Vec2& p) {
  if (!inside_ring(polygon.outer.points_m, p)) return false;
  return std::none_of(polygon.holes.begin(), polygon.holes.end(),
                      [&](const model::Ring2& hole) { return inside_ring(hole.points_m, p); });
}

void orient(std::vector<Vec2>& ring, bool counter_clockwise) {
  if ((ring_signed_area(ring) > 0.0) != counter_clockwise) std::reverse(ring.begin(), ring.end());
}

// ---------------------------------------------------------------------------------------------
// Roof surfaces: a height z(x, y) that is a function of the position alone, and the crease
// lines across which it bends. Noding the creases with the footprint's rings cuts the footprint
// into faces; triangulating each face and lifting every vertex with z gives a roof whose edges
// meet exactly, because shared points are computed once by the noder and z depends only on
// the point.

struct Plane {  // z = a x + b y + c, local metres
  double a = 0.0, b = 0.0, c = 0.0;
  double at(const Vec2& p) const { return a * p.x() + b * p.y() + c; }
};

struct RoofSurface {
  std::vector<std::vector<Vec2>> closed_creases;  // rings (the closing point is implied)
  std::vector<std::vector<Vec2>> open_creases;    // polylines
  std::function<double(const Vec2&)> height_m;    // absolute z
  bool flat = false;
};

// The roof's axes: u along the ridge, v across it; extents of the footprint's hull around
// `center` along each.
struct RoofFrame {
  Vec2 center = Vec2::Zero();
  Vec2 u = Vec2::UnitX();
  Vec2 v = Vec2::UnitY();
  double half_length_m = 0.0;  // along u
  double half_width_m = 0.0;   // along v
};

RoofFrame frame_with_axes(const std::vector<Vec2>& hull, const Vec2& u) {
  RoofFrame f;
  f.u = u.normalized();
  f.v = left_normal(f.u);
  double u_min = std::numeric_limits<double>::infinity(), u_max = -u_min;
  double v_min = u_min, v_max = -u_min;
  for (const auto& p : hull) {
    u_min = std::min(u_min, f.u.dot(p));
    u_max = std::max(u_max, f.u.dot(p));
    v_min = std::min(v_min, f.v.dot(p));
    v_max = std::max(v_max, f.v.dot(p));
  }
  f.center = f.u * (0.5 * (u_min + u_max)) + f.v * (0.5 * (v_min + v_max));
  f.half_length_m = 0.5 * (u_max - u_min);
  f.half_width_m = 0.5 * (v_max - v_min);
  return f;
}

RoofFrame roof_frame(const std::vector<Vec2>& hull, const model::BuildingShape& shape, double convergence_rad) {
  if (shape.roof_direction_rad && std::isfinite(*shape.roof_direction_rad)) {
    // roof:direction is the compass bearing the slope faces; the ridge runs across it.
    const double bearing_grid = *shape.roof_direction_rad - convergence_rad;
    const Vec2 downhill(std::sin(bearing_grid), std::cos(bearing_grid));  // east, north
    // u = downhill rotated clockwise, so that v = left_normal(u) = downhill.
    return frame_with_axes(hull, Vec2(downhill.y(), -downhill.x()));
  }
  // Minimum-area bounding rectangle: one of its sides lies along a hull edge.
  RoofFrame best;
  double best_area = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Vec2 edge = hull[(i + 1) % hull.size()] - hull[i];
    if (edge.norm() == 0.0) continue;
    RoofFrame f = frame_with_axes(hull, edge);
    const double area = f.half_length_m * f.half_width_m;
    if (area < best_area) {
      best_area = area;
      best = f;
    }
  }
  const bool u_is_long = best.half_length_m >= best.half_width_m;
  const bool want_long = shape.roof_orientation == model::RoofOrientation::along;
  if (u_is_long != want_long) best = frame_with_axes(hull, best.v);
  return best;
}

// z = z0 + gu * (u·(p - c)) + gv * (v·(p - c)) as a plane in local coordinates.
Plane frame_plane(const RoofFrame& f, double z0, double gu, double gv) {
  Plane p;
  p.a = gu * f.u.x() + gv * f.v.x();
  p.b = gu * f.u.y() + gv * f.v.y();
  p.c = z0 - (p.a * f.center.x() + p.b * f.center.y());
  return p;
}

// Sutherland-Hodgman clip of a convex polygon to {p : g(p) <= 0} for a linear g.
std::vector<Vec2> clip(const std::vector<Vec2>& polygon, const Plane& g) {
  std::vector<Vec2> out;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Vec2& a = polygon[i];
    const Vec2& b = polygon[(i + 1) % polygon.size()];
    const double ga = g.at(a), gb = g.at(b);
    if (ga <= 0.0) out.push_back(a);
    if ((ga < 0.0 && gb > 0.0) || (ga > 0.0 && gb < 0.0)) out.push_back(a + (b - a) * (ga / (ga - gb)));
  }
  return out;
}

// A roof that is the lower envelope of planes (every such roof is concave, as roofs without
// valleys are): the region where plane i is lowest is convex, the intersection of half-planes
// P_i <= P_j, and the boundaries of these cells are the creases.
RoofSurface lower_envelope(std::vector<Plane> planes, const std::vector<Vec2>& bounds, double eaves_z,
                           double top_z) {
  RoofSurface s;
  const double bounds_area = std::abs(ring_signed_area(bounds));
  for (std::size_t i = 0; i < planes.size(); ++i) {
    std::vector<Vec2> cell = bounds;
    for (std::size_t j = 0; j < planes.size() && !cell.empty(); ++j) {
      if (j == i) continue;
      const Plane g{planes[i].a - planes[j].a, planes[i].b - planes[j].b, planes[i].c - planes[j].c};
      if (g.a == 0.0 && g.b == 0.0 && g.c == 0.0) {
        if (j < i) cell.clear();  // a duplicate plane: the first copy owns the cell
        continue;
      }
      cell = clip(cell, g);
    }
    // Cells without area (a plane touching the envelope only along a line) add no crease that
    // their neighbours do not already have.
    if (cell.size() >= 3 && std::abs(ring_signed_area(cell)) > 1e-12 * bounds_area)
      s.closed_creases.push_back(std::move(cell));
  }
  s.height_m = [planes = std::move(planes), eaves_z, top_z](const Vec2& p) {
    double z = top_z;
    for (const auto& plane : planes) z = std::min(z, plane.at(p));
    return std::clamp(z, eaves_z, top_z);
  };
  return s;
}

// Roofs over the footprint's convex hull that rise from the hull towards an apex (pyramidal,
// cone, dome, onion). gauge(p) is 1 on the hull and 0 at the apex, linear on each sector
// apex-edge; the height is eaves + h * profile(gauge). The creases are the rays to the hull's
// vertices and, for curved profiles, the hull scaled about the apex at each sample.
RoofSurface radial_roof(const std::vector<Vec2>& hull, double eaves_z, double top_z,
                        const std::vector<double>& ring_gauges, std::function<double(double)> profile) {
  RoofSurface s;
  // The hull's area centroid is strictly inside a hull with area.
  Vec2 apex = Vec2::Zero();
  double twice_area = 0.0;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Vec2& a = hull[i];
    const Vec2& b = hull[(i + 1) % hull.size()];
    const double w = cross(a, b);
    twice_area += w;
    apex += (a + b) * w;
  }
  apex /= 3.0 * twice_area;
  struct Edge {
    Vec2 a, inward;
    double apex_distance;
  };
  std::vector<Edge> edges;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Vec2 d = hull[(i + 1) % hull.size()] - hull[i];
    const Vec2 n = left_normal(d).normalized();
    const double apex_distance = n.dot(apex - hull[i]);
    if (apex_distance > 0.0) edges.push_back({hull[i], n, apex_distance});
  }
  for (const auto& p : hull) s.open_creases.push_back({apex, p});
  for (double t : ring_gauges) {
    std::vector<Vec2> ring;
    for (const auto& p : hull) ring.push_back(apex + t * (p - apex));
    s.closed_creases.push_back(std::move(ring));
  }
  s.height_m = [edges = std::move(edges), profile = std::move(profile), eaves_z, top_z](const Vec2& p) {
    double gauge = 0.0;
    for (const auto& e : edges) gauge = std::max(gauge, 1.0 - e.inward.dot(p - e.a) / e.apex_distance);
    gauge = std::clamp(gauge, 0.0, 1.0);
    return std::clamp(eaves_z + (top_z - eaves_z) * profile(gauge), eaves_z, top_z);
  };
  return s;
}

RoofSurface roof_surface(model::RoofShape shape_kind, const model::BuildingShape& shape, const std::vector<Vec2>& hull,
                         const std::vector<Vec2>& bounds, double eaves_z, double top_z,
                         const VolumeMeshOptions& options) {
  const double h = top_z - eaves_z;
  const int n = std::max(1, options.curve_segments);
  const double E = eaves_z, T = top_z;
  switch (shape_kind) {
  case model::RoofShape::pyramidal:
  case model::RoofShape::cone:
    return radial_roof(hull, E, T, {}, [](double t) { return 1.0 - t; });
  case model::RoofShape::dome: {
    // Rings evenly spaced in angle on a quarter circle: dense near the steep eaves.
    std::vector<double> gauges;
    for (int k = 1; k < n; ++k) gauges.push_back(std::cos(0.5 * std::numbers::pi * k / n));
    return radial_roof(hull, E, T, gauges, [](double t) { return std::sqrt(std::max(0.0, 1.0 - t * t)); });
  }
  case model::RoofShape::onion: {
    // A height field cannot overhang: a steep bulb that narrows to a point.
    std::vector<double> gauges;
    for (int k = 1; k < n; ++k) gauges.push_back(static_cast<double>(k) / n);
    return radial_roof(hull, E, T, gauges, [](double t) {
      return 0.6 * std::sqrt(std::max(0.0, 1.0 - t * t)) + 0.4 * (1.0 - t) * (1.0 - t) * (1.0 - t);
    });
  }
  default:
    break;
  }

  const RoofFrame f = roof_frame(hull, shape, options.grid_convergence_rad);
  const double W = f.half_width_m, L = f.half_length_m;
  std::vector<Plane> planes;
  const Plane top = frame_plane(f, T, 0.0, 0.0);
  // Gambrel/mansard: the lower, steeper part rises 60 % of the roof over the outer 25 % of the
  // half width; both parts are planes, the upper one less steep, so the envelope is concave.
  const double lower_slope = 0.6 * h / (0.25 * W), upper_slope = 0.4 * h / (0.75 * W);
  switch (shape_kind) {
  case model::RoofShape::skillion:
    // High along the far side from the downhill direction v.
    planes.push_back(frame_plane(f, T - 0.5 * h, 0.0, -h / (2.0 * W)));
    break;
  case model::RoofShape::gabled:
    for (double sigma : {1.0, -1.0}) planes.push_back(frame_plane(f, T, 0.0, -sigma * h / W));
    break;
  case model::RoofShape::saltbox: {
    const double r = 0.4 * W;  // ridge offset towards +v: a short steep side and a long one
    planes.push_back(frame_plane(f, T + h * r / (W - r), 0.0, -h / (W - r)));
    planes.push_back(frame_plane(f, T - h * r / (W + r), 0.0, h / (W + r)));
    break;
  }
  case model::RoofShape::hipped:
  case model::RoofShape::half_hipped: {
    // Hips at the slope of the sides; a half-hip starts at half the roof height.
    const double hip_base = shape_kind == model::RoofShape::hipped ? E : E + 0.5 * h;
    for (double sigma : {1.0, -1.0}) {
      planes.push_back(frame_plane(f, T, 0.0, -sigma * h / W));
      planes.push_back(frame_plane(f, hip_base + h * L / W, -sigma * h / W, 0.0));
    }
    planes.push_back(top);
    break;
  }
  case model::RoofShape::gambrel:
  case model::RoofShape::mansard:
    for (double sigma : {1.0, -1.0}) {
      planes.push_back(frame_plane(f, E + lower_slope * W, 0.0, -sigma * lower_slope));
      planes.push_back(frame_plane(f, T, 0.0, -sigma * upper_slope));
      if (shape_kind == model::RoofShape::mansard) {
        planes.push_back(frame_plane(f, E + lower_slope * L, -sigma * lower_slope, 0.0));
        planes.push_back(frame_plane(f, E + 0.6 * h + upper_slope * (L - 0.25 * W), -sigma * upper_slope, 0.0));
      }
    }
    planes.push_back(top);
    break;
  case model::RoofShape::round:
    // A barrel: chords of a quarter circle on each side; the chords of a concave profile are
    // its lower envelope.
    for (double sigma : {1.0, -1.0}) {
      for (int k = 0; k < n; ++k) {
        const double a0 = 0.5 * std::numbers::pi * k / n, a1 = 0.5 * std::numbers::pi * (k + 1) / n;
        const double s0 = W * std::cos(a0), s1 = W * std::cos(a1);
        const double z0 = E + h * std::sin(a0), z1 = E + h * std::sin(a1);
        const double slope = (z1 - z0) / (s1 - s0);  // dz per metre of sigma*v
        planes.push_back(frame_plane(f, z0 - slope * s0, 0.0, sigma * slope));
      }
    }
    break;
  default:
    break;
  }
  return lower_envelope(std::move(planes), bounds, E, T);
}

// ---------------------------------------------------------------------------------------------
// GEOS noding and polygonising of the footprint with the creases.

GeosGeometryPtr line_string(const GeosContext& context, const std::vector<Vec2>& points, bool closed) {
  std::vector<double> xy;
  for (const auto& p : points) {
    xy.push_back(p.x());
    xy.push_back(p.y());
  }
  if (closed) {
    xy.push_back(points.front().x());
    xy.push_back(points.front().y());
  }
  GEOSCoordSequence* sequence =
      GEOSCoordSeq_copyFromBuffer_r(context.handle(), xy.data(), static_cast<unsigned int>(xy.size() / 2), 0, 0);
  if (sequence == nullptr) context.fail("GEOSCoordSeq_copyFromBuffer_r");
  return own(context, GEOSGeom_createLineString_r(context.handle(), sequence), "GEOSGeom_createLineString_r");
}

// The faces of the arrangement of the footprint's rings and the creases that lie inside the
// footprint, as valid polygons in local coordinates.
model::MultiPolygon2 roof_faces(const GeosContext& context, const model::Polygon2& footprint, const RoofSurface& surface,
                         double snap_grid_m) {
  if (surface.flat && footprint.holes.empty()) return {footprint};
  const GEOSContextHandle_t h = context.handle();
  std::vector<GeosGeometryPtr> lines;
  lines.push_back(line_string(context, footprint.outer.points_m, true));
  for (const auto& hole : footprint.holes) lines.push_back(line_string(context, hole.points_m, true));
  for (const auto& c : surface.closed_creases)
    if (c.size() >= 2) lines.push_back(line_string(context, c, true));
  for (const auto& c : surface.open_creases)
    if (c.size() >= 2 && c.front() != c.back()) lines.push_back(line_string(context, c, false));
  std::vector<GEOSGeometry*> raw;
  for (auto& l : lines) raw.push_back(l.get());
  GeosGeometryPtr collection = own(
      context, GEOSGeom_createCollection_r(h, GEOS_MULTILINESTRING, raw.data(), static_cast<unsigned>(raw.size())),
      "GEOSGeom_createCollection_r");
  for (auto& l : lines) static_cast<void>(l.release());  // owned by `collection` now
  // Snap rounding nodes all lines robustly: crossing points are computed once, on a grid, and
  // near-coincident crease points collapse instead of leaving sliver faces.
  GeosGeometryPtr noded = own(context, GEOSUnaryUnionPrec_r(h, collection.get(), snap_grid_m), "GEOSUnaryUnionPrec_r");
  const GEOSGeometry* noded_raw = noded.get();
  GeosGeometryPtr faces = own(context, GEOSPolygonize_r(h, &noded_raw, 1), "GEOSPolygonize_r");
  model::MultiPolygon2 out;
  const int count = GEOSGetNumGeometries_r(h, faces.get());
  for (int i = 0; i < count; ++i) {
    const GEOSGeometry* face = GEOSGetGeometryN_r(h, faces.get(), i);
    GeosGeometryPtr point = own(context, GEOSPointOnSurface_r(h, face), "GEOSPointOnSurface_r");
    double x = 0.0, y = 0.0;
    if (GEOSGeomGetX_r(h, point.get(), &x) == 0 || GEOSGeomGetY_r(h, point.get(), &y) == 0)
      context.fail("GEOSGeomGetX_r");
    if (!inside_polygon(footprint, Vec2(x, y))) continue;
    for (auto& polygon : polygons_from_geos(context, face)) out.push_back(std::move(polygon));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Mesh assembly

class MeshBuilder {
public:
  explicit MeshBuilder(const Vec2& origin) : origin_(origin) {}

  // A vertex at local (x, y) and absolute z; shared with earlier vertices of the same position,
  // normal and uv (so coplanar triangles share vertices, faces of different planes do not).
  std::uint32_t vertex(const Vec2& local, double z_m, const Eigen::Vector3f& normal, const Eigen::Vector2f& uv) {
    const Eigen::Vector3d position(local.x() + origin_.x(), local.y() + origin_.y(), z_m);
    const std::array<double, 8> key{position.x(), position.y(), position.z(), normal.x(),
                                    normal.y(),   normal.z(),   uv.x(),       uv.y()};
    const auto [it, inserted] = index_.try_emplace(key, static_cast<std::uint32_t>(mesh_.positions_m.size()));
    if (inserted) {
      mesh_.positions_m.push_back(position);
      mesh_.normals.push_back(normal);
      mesh_.uvs_m.push_back(uv);
    }
    return it->second;
  }

  void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    mesh_.indices.insert(mesh_.indices.end(), {a, b, c});
  }

  Eigen::Vector2f plan_uv(const Vec2& local) const {
    return Eigen::Vector2f(static_cast<float>(local.x() + origin_.x()), static_cast<float>(local.y() + origin_.y()));
  }

  model::Mesh take() { return std::move(mesh_); }

private:
  Vec2 origin_;
  model::Mesh mesh_;
  std::map<std::array<double, 8>, std::uint32_t> index_;
};

Eigen::Vector3f unit_normal(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                            const Eigen::Vector3f& fallback) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double norm = n.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) return fallback;
  return (n / norm).cast<float>();
}

using Edge2 = std::pair<Vec2, Vec2>;
struct EdgeLess {
  bool operator()(const Edge2& a, const Edge2& b) const {
    PointLess less;
    if (less(a.first, b.first)) return true;
    if (less(b.first, a.first)) return false;
    return less(a.second, b.second);
  }
};

bool finite_ring(const model::Ring2& ring) {
  return std::all_of(ring.points_m.begin(), ring.points_m.end(), [](const Vec2& p) { return p.allFinite(); });
}

} // namespace

model::Mesh build_volume_mesh(const GeosContext& context, const model::Polygon2& footprint, const model::BuildingShape& shape,
                       double ground_z_m, const VolumeMeshOptions& options, VolumeMeshOutcome* outcome_out) {
  VolumeMeshOutcome outcome;
  auto skip = [&](const std::string& reason) {
    outcome.kind = VolumeMeshOutcome::skipped;
    outcome.reason = reason;
    if (outcome_out != nullptr) *outcome_out = outcome;
    return model::Mesh{};
  };
  auto adjust = [&](const std::string& reason) {
    outcome.kind = VolumeMeshOutcome::adjusted;
    if (!outcome.reason.empty()) outcome.reason += ',';
    outcome.reason += reason;
  };

  if (!finite_ring(footprint.outer) || !std::all_of(footprint.holes.begin(), footprint.holes.end(), finite_ring))
    return skip("nan_coordinate");
  if (!std::isfinite(ground_z_m) || !std::isfinite(shape.min_height_m) || !std::isfinite(shape.height_m) ||
      !std::isfinite(shape.roof_height_m))
    return skip("non_finite_height");
  if (footprint.outer.points_m.size() < 3 || !(area_m2(footprint) > 0.0)) return skip("degenerate_footprint");

  const double floor_z = ground_z_m + shape.min_height_m;
  const double top_z = ground_z_m + shape.height_m;
  if (!(top_z > floor_z)) return skip("non_positive_height");
  double eaves_z = top_z - std::max(0.0, shape.roof_height_m);
  if (eaves_z < floor_z) {
    // A roof taller than the volume, or a roof-only part whose min_height lies above the
    // eaves: the roof starts at the floor.
    adjust(shape.roof_height_m > shape.height_m ? "roof_taller_than_volume" : "roof_below_floor");
    eaves_z = floor_z;
  }
  model::RoofShape kind = shape.roof_shape;
  if (!(top_z > eaves_z)) kind = model::RoofShape::flat;

  // Local copy of the footprint, normalised: outer CCW, holes CW.
  const Vec2 origin = footprint.outer.points_m.front();
  model::Polygon2 local;
  for (const auto& p : footprint.outer.points_m) local.outer.points_m.push_back(p - origin);
  orient(local.outer.points_m, true);
  for (const auto& hole : footprint.holes) {
    model::Ring2 ring;
    for (const auto& p : hole.points_m) ring.points_m.push_back(p - origin);
    orient(ring.points_m, false);
    local.holes.push_back(std::move(ring));
  }

  RoofSurface surface;
  if (kind == model::RoofShape::flat) {
    surface.flat = true;
    surface.height_m = [top_z](const Vec2&) { return top_z; };
  } else {
    const std::vector<Vec2> hull = convex_hull(local.outer.points_m);
    if (hull.size() < 3 || !(std::abs(ring_signed_area(hull)) > 0.0)) return skip("degenerate_footprint");
    double x_min = std::numeric_limits<double>::infinity(), y_min = x_min, x_max = -x_min, y_max = -x_min;
    for (const auto& p : hull) {
      x_min = std::min(x_min, p.x());
      x_max = std::max(x_max, p.x());
      y_min = std::min(y_min, p.y());
      y_max = std::max(y_max, p.y());
    }
    const double margin = 1.0 + 0.01 * std::max(x_max - x_min, y_max - y_min);
    const std::vector<Vec2> bounds{{x_min - margin, y_min - margin}, {x_max + margin, y_min - margin},
                                   {x_max + margin, y_max + margin}, {x_min - margin, y_max + margin}};
    surface = roof_surface(kind, shape, hull, bounds, eaves_z, top_z, options);
  }

  // A north-south cut through every hole joins it to the outer ring, so that no face keeps a
  // hole: GEOS 3.11's triangulator cannot join a hole that touches the outer ring (it fails
  // with "Unable to find a convex corner"), and faces without holes avoid that code entirely.
  // The cut only adds vertices where it crosses rings; the roof does not bend there.
  if (!local.holes.empty()) {
    double y_min = std::numeric_limits<double>::infinity(), y_max = -y_min;
    for (const auto& p : local.outer.points_m) {
      y_min = std::min(y_min, p.y());
      y_max = std::max(y_max, p.y());
    }
    for (const auto& hole : local.holes) {
      double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min;
      for (const auto& p : hole.points_m) {
        x_min = std::min(x_min, p.x());
        x_max = std::max(x_max, p.x());
      }
      // Strictly between the hole's extreme x, the line crosses the hole's interior.
      const double x = 0.5 * (x_min + x_max);
      surface.open_creases.push_back({Vec2(x, y_min - 1.0), Vec2(x, y_max + 1.0)});
    }
  }

  try {
    const double grid = options.snap_grid_m > 0.0 ? options.snap_grid_m : 1e-5;
    const model::MultiPolygon2 faces = roof_faces(context, local, surface, grid);
    if (faces.empty()) return skip("degenerate_footprint");

    MeshBuilder builder(origin);
    const Eigen::Vector3f up(0.0f, 0.0f, 1.0f), down(0.0f, 0.0f, -1.0f);
    std::set<Edge2, EdgeLess> directed;
    for (const auto& face_in : faces) {
      model::Polygon2 face = face_in;
      orient(face.outer.points_m, true);
      for (auto& hole : face.holes) orient(hole.points_m, false);
      auto add_ring = [&](const std::vector<Vec2>& ring) {
        for (std::size_t i = 0; i < ring.size(); ++i) directed.insert({ring[i], ring[(i + 1) % ring.size()]});
      };
      add_ring(face.outer.points_m);
      for (const auto& hole : face.holes) add_ring(hole.points_m);

      for (const auto& t : triangulate(context, face)) {
        std::array<Eigen::Vector3d, 3> p;
        for (int k = 0; k < 3; ++k) p[k] = Eigen::Vector3d(t.v[k].x(), t.v[k].y(), surface.height_m(t.v[k]));
        const Eigen::Vector3f n = unit_normal(p[0], p[1], p[2], up);
        std::array<std::uint32_t, 3> roof{}, floor{};
        for (int k = 0; k < 3; ++k) {
          roof[k] = builder.vertex(t.v[k], p[k].z(), n, builder.plan_uv(t.v[k]));
          floor[k] = builder.vertex(t.v[k], floor_z, down, builder.plan_uv(t.v[k]));
        }
        builder.triangle(roof[0], roof[1], roof[2]);
        builder.triangle(floor[0], floor[2], floor[1]);
      }
    }

    // Walls along the edges that only one inside face uses: the footprint's rings, split at
    // every crease. Chained ring by ring so that u runs continuously along the facade.
    std::multimap<Vec2, Vec2, PointLess> next;
    for (const auto& e : directed)
      if (!directed.count({e.second, e.first})) next.emplace(e.first, e.second);
    while (!next.empty()) {
      auto it = next.begin();
      double u_m = 0.0;
      while (it != next.end()) {
        const Vec2 a = it->first, b = it->second;
        next.erase(it);
        const Vec2 d = b - a;
        const double length = d.norm();
        const Eigen::Vector3f n =
            Eigen::Vector3d(d.y() / length, -d.x() / length, 0.0).cast<float>();  // interior on the left
        const double za = surface.height_m(a), zb = surface.height_m(b);
        const auto u0 = static_cast<float>(u_m), u1 = static_cast<float>(u_m + length);
        const std::uint32_t a0 = builder.vertex(a, floor_z, n, {u0, 0.0f});
        const std::uint32_t b0 = builder.vertex(b, floor_z, n, {u1, 0.0f});
        const std::uint32_t b1 = builder.vertex(b, zb, n, {u1, static_cast<float>(zb - floor_z)});
        const std::uint32_t a1 = builder.vertex(a, za, n, {u0, static_cast<float>(za - floor_z)});
        // Where the roof meets the floor (a wall of zero height) the triangle would collapse.
        if (zb > floor_z) builder.triangle(a0, b0, b1);
        if (za > floor_z) builder.triangle(a0, b1, a1);
        u_m += length;
        it = next.find(b);
      }
    }
    if (outcome_out != nullptr) *outcome_out = outcome;
    return builder.take();
  } catch (const GeosError& e) {
    return skip(std::string("geos_error: ") + e.what());
  }
}

} // namespace ave::world::mesh
