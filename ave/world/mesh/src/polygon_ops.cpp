#include "ave/world/mesh/polygon_ops.hpp"

#include <geos_c.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace ave::world::mesh {

// ---------------------------------------------------------------------------------------------
// Context

struct GeosContext::State {
  GEOSContextHandle_t handle = nullptr;
  std::string last_error;
};

namespace {
// GEOS calls this with the context's State (not the GeosContext, whose address changes when it
// is moved) as user data; the State lives on the heap for exactly that reason.
void capture_error(const char* message, void* user_data) {
  auto* state = static_cast<std::string*>(user_data);
  *state = message != nullptr ? message : "unknown GEOS error";
}
void ignore_notice(const char*, void*) {}
} // namespace

GeosContext::GeosContext() : state_(std::make_unique<State>()) {
  state_->handle = GEOS_init_r();
  if (state_->handle == nullptr) throw GeosError("GEOS_init_r failed");
  GEOSContext_setErrorMessageHandler_r(state_->handle, capture_error, &state_->last_error);
  GEOSContext_setNoticeMessageHandler_r(state_->handle, ignore_notice, nullptr);
}

GeosContext::~GeosContext() {
  if (state_ && state_->handle != nullptr) GEOS_finish_r(state_->handle);
}

GeosContext::GeosContext(GeosContext&&) noexcept = default;

GeosContext& GeosContext::operator=(GeosContext&& other) noexcept {
  if (this != &other) {
    if (state_ && state_->handle != nullptr) GEOS_finish_r(state_->handle);
    state_ = std::move(other.state_);
  }
  return *this;
}

GEOSContextHandle_HS* GeosContext::handle() const {
  if (!state_) throw GeosError("use of a moved-from GeosContext");
  return state_->handle;
}

const std::string& GeosContext::last_error() const {
  static const std::string none;
  return state_ ? state_->last_error : none;
}

void GeosContext::clear_error() const {
  if (state_) state_->last_error.clear();
}

void GeosContext::fail(const std::string& operation) const {
  const std::string message = last_error().empty() ? "failed" : last_error();
  clear_error();
  throw GeosError(operation + ": " + message);
}

void GeosGeometryDeleter::operator()(GEOSGeom_t* geometry) const noexcept {
  if (geometry != nullptr && handle != nullptr) GEOSGeom_destroy_r(handle, geometry);
}

GeosGeometryPtr own(const GeosContext& context, GEOSGeom_t* geometry, const std::string& operation) {
  if (geometry == nullptr) context.fail(operation);
  return GeosGeometryPtr(geometry, GeosGeometryDeleter{context.handle()});
}

// ---------------------------------------------------------------------------------------------
// Conversions

namespace {

GEOSGeometry* make_ring(const GeosContext& context, const model::Ring2& ring) {
  if (ring.points_m.size() < 3) throw GeosError("to_geos: ring with fewer than 3 points");
  std::vector<double> xy;
  xy.reserve(2 * ring.points_m.size() + 2);
  for (const auto& p : ring.points_m) {
    xy.push_back(p.x());
    xy.push_back(p.y());
  }
  xy.push_back(ring.points_m.front().x());  // GEOS rings repeat the first point at the end
  xy.push_back(ring.points_m.front().y());
  GEOSCoordSequence* sequence = GEOSCoordSeq_copyFromBuffer_r(context.handle(), xy.data(),
                                                               static_cast<unsigned int>(xy.size() / 2), 0, 0);
  if (sequence == nullptr) context.fail("GEOSCoordSeq_copyFromBuffer_r");
  // The ring takes ownership of the sequence, also when it fails.
  GEOSGeometry* result = GEOSGeom_createLinearRing_r(context.handle(), sequence);
  if (result == nullptr) context.fail("GEOSGeom_createLinearRing_r");
  return result;
}

model::Ring2 ring_from_geos(const GeosContext& context, const GEOSGeometry* ring) {
  model::Ring2 out;
  const GEOSCoordSequence* sequence = GEOSGeom_getCoordSeq_r(context.handle(), ring);
  if (sequence == nullptr) context.fail("GEOSGeom_getCoordSeq_r");
  unsigned int size = 0;
  if (GEOSCoordSeq_getSize_r(context.handle(), sequence, &size) == 0)
    context.fail("GEOSCoordSeq_getSize_r");
  if (size == 0) return out;
  std::vector<double> xy(2 * static_cast<std::size_t>(size));
  if (GEOSCoordSeq_copyToBuffer_r(context.handle(), sequence, xy.data(), 0, 0) == 0)
    context.fail("GEOSCoordSeq_copyToBuffer_r");
  out.points_m.reserve(size);
  for (unsigned int i = 0; i + 1 < size; ++i)  // drop the closing point
    out.points_m.emplace_back(xy[2 * i], xy[2 * i + 1]);
  return out;
}

void collect_polygons(const GeosContext& context, const GEOSGeometry* geometry, model::MultiPolygon2& out) {
  const int type = GEOSGeomTypeId_r(context.handle(), geometry);
  if (type == GEOS_POLYGON) {
    if (GEOSisEmpty_r(context.handle(), geometry) == 1) return;
    model::Polygon2 polygon;
    const GEOSGeometry* shell = GEOSGetExteriorRing_r(context.handle(), geometry);
    if (shell == nullptr) context.fail("GEOSGetExteriorRing_r");
    polygon.outer = ring_from_geos(context, shell);
    const int holes = GEOSGetNumInteriorRings_r(context.handle(), geometry);
    if (holes < 0) context.fail("GEOSGetNumInteriorRings_r");
    for (int i = 0; i < holes; ++i) {
      const GEOSGeometry* hole = GEOSGetInteriorRingN_r(context.handle(), geometry, i);
      if (hole == nullptr) context.fail("GEOSGetInteriorRingN_r");
      polygon.holes.push_back(ring_from_geos(context, hole));
    }
    out.push_back(std::move(polygon));
  } else if (type == GEOS_MULTIPOLYGON || type == GEOS_GEOMETRYCOLLECTION) {
    const int parts = GEOSGetNumGeometries_r(context.handle(), geometry);
    if (parts < 0) context.fail("GEOSGetNumGeometries_r");
    for (int i = 0; i < parts; ++i)
      collect_polygons(context, GEOSGetGeometryN_r(context.handle(), geometry, i), out);
  } else if (type < 0) {
    context.fail("GEOSGeomTypeId_r");
  }
}

} // namespace

GeosGeometryPtr to_geos(const GeosContext& context, const model::Polygon2& polygon) {
  // Rings are owned by this vector until GEOSGeom_createPolygon_r takes them all.
  std::vector<GeosGeometryPtr> rings;
  rings.push_back(own(context, make_ring(context, polygon.outer), "to_geos"));
  for (const auto& hole : polygon.holes) rings.push_back(own(context, make_ring(context, hole), "to_geos"));
  std::vector<GEOSGeometry*> holes;
  for (std::size_t i = 1; i < rings.size(); ++i) holes.push_back(rings[i].get());
  GEOSGeometry* result = GEOSGeom_createPolygon_r(context.handle(), rings[0].get(), holes.data(),
                                                  static_cast<unsigned int>(holes.size()));
  if (result == nullptr) context.fail("GEOSGeom_createPolygon_r");
  for (auto& ring : rings) static_cast<void>(ring.release());  // now owned by `result`
  return GeosGeometryPtr(result, GeosGeometryDeleter{context.handle()});
}

model::MultiPolygon2 polygons_from_geos(const GeosContext& context, const GEOSGeom_t* geometry) {
  model::MultiPolygon2 out;
  if (geometry != nullptr) collect_polygons(context, geometry, out);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Areas

double signed_area_m2(const model::Ring2& ring) {
  const auto& p = ring.points_m;
  if (p.size() < 3) return 0.0;
  // Relative to the first point: world coordinates can be kilometres from the anchor, and
  // products of large coordinates would cancel catastrophically.
  const Eigen::Vector2d origin = p.front();
  double twice = 0.0;
  for (std::size_t i = 1; i + 1 < p.size(); ++i) {
    const Eigen::Vector2d a = p[i] - origin;
    const Eigen::Vector2d b = p[i + 1] - origin;
    twice += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * twice;
}

double area_m2(const model::Polygon2& polygon) {
  double area = std::abs(signed_area_m2(polygon.outer));
  for (const auto& hole : polygon.holes) area -= std::abs(signed_area_m2(hole));
  return area;
}

double area_m2(const Triangle2& t) {
  const Eigen::Vector2d a = t.v[1] - t.v[0];
  const Eigen::Vector2d b = t.v[2] - t.v[0];
  return 0.5 * (a.x() * b.y() - a.y() * b.x());
}

// ---------------------------------------------------------------------------------------------
// make_valid

namespace {

void add_reason(RepairOutcome& outcome, const std::string& reason) {
  if (outcome.reason.find(reason) != std::string::npos) return;
  if (!outcome.reason.empty()) outcome.reason += ',';
  outcome.reason += reason;
}

bool finite(const model::Ring2& ring) {
  return std::all_of(ring.points_m.begin(), ring.points_m.end(),
                     [](const Eigen::Vector2d& p) { return p.allFinite(); });
}

// Removes exactly repeated consecutive points (and a repeated closing point), then the tips of
// zero-width spikes (a -> b -> back towards a along the same line), which make rings invalid
// without enclosing area. Says what it removed besides a closing point.
struct CleanResult {
  bool repeated = false;
  bool spike = false;
};
CleanResult clean_ring(model::Ring2& ring) {
  auto& p = ring.points_m;
  CleanResult result;
  bool& changed = result.repeated;
  if (p.size() >= 2 && p.front() == p.back()) p.pop_back();  // the format's closing point
  std::vector<Eigen::Vector2d> out;
  out.reserve(p.size());
  for (const auto& q : p) {
    if (!out.empty() && out.back() == q) {
      changed = true;
      continue;
    }
    out.push_back(q);
  }
  while (out.size() >= 2 && out.front() == out.back()) {
    out.pop_back();
    changed = true;
  }
  // Spike removal, repeated until stable, since removing one tip can expose another.
  bool removed = true;
  while (removed && out.size() >= 3) {
    removed = false;
    for (std::size_t i = 0; i < out.size() && out.size() >= 3; ++i) {
      const auto& a = out[(i + out.size() - 1) % out.size()];
      const auto& b = out[i];
      const auto& c = out[(i + 1) % out.size()];
      const Eigen::Vector2d ab = b - a;
      const Eigen::Vector2d bc = c - b;
      const double cross = ab.x() * bc.y() - ab.y() * bc.x();
      const bool backtracks = ab.dot(bc) < 0.0 &&
                              std::abs(cross) <= 1e-12 * ab.norm() * bc.norm();
      if (a == c || backtracks) {
        out.erase(out.begin() + static_cast<std::ptrdiff_t>(i));
        // The neighbours may now repeat each other.
        if (out.size() >= 2) {
          const std::size_t j = i % out.size();
          const std::size_t k = (j + out.size() - 1) % out.size();
          if (out[j] == out[k]) out.erase(out.begin() + static_cast<std::ptrdiff_t>(j));
        }
        removed = result.spike = true;
        break;
      }
    }
  }
  p = std::move(out);
  return result;
}

void orient(model::Ring2& ring, bool counter_clockwise) {
  if ((signed_area_m2(ring) > 0.0) != counter_clockwise)
    std::reverse(ring.points_m.begin(), ring.points_m.end());
}

void normalise(model::Polygon2& polygon) {
  orient(polygon.outer, true);
  for (auto& hole : polygon.holes) orient(hole, false);
}

std::string reason_from_geos(const std::string& geos_reason) {
  if (geos_reason.find("elf-intersection") != std::string::npos) return "self_intersection";
  if (geos_reason.find("Too few points") != std::string::npos) return "too_few_points";
  if (geos_reason.find("ole") != std::string::npos) return "invalid_hole";
  if (geos_reason.find("disconnected") != std::string::npos) return "disconnected_interior";
  if (geos_reason.find("Invalid Coordinate") != std::string::npos) return "nan_coordinate";
  return "invalid_geometry";
}

struct MakeValidParamsDeleter {
  GEOSContextHandle_t handle;
  void operator()(GEOSMakeValidParams* p) const noexcept { GEOSMakeValidParams_destroy_r(handle, p); }
};

} // namespace

model::MultiPolygon2 make_valid(const GeosContext& context, const model::Polygon2& input, double min_area_m2,
                         RepairOutcome* outcome_out) {
  RepairOutcome outcome;
  model::MultiPolygon2 result;
  auto finish = [&](RepairOutcome::Kind kind) {
    outcome.kind = kind;
    if (kind == RepairOutcome::dropped) result.clear();
    if (outcome_out != nullptr) *outcome_out = outcome;
    return result;
  };

  if (!finite(input.outer) || !std::all_of(input.holes.begin(), input.holes.end(), finite)) {
    add_reason(outcome, "nan_coordinate");
    return finish(RepairOutcome::dropped);
  }
  model::Polygon2 polygon;
  polygon.outer = input.outer;
  bool repaired = false;
  auto note_clean = [&](const CleanResult& cleaned) {
    if (cleaned.repeated) add_reason(outcome, "repeated_points");
    if (cleaned.spike) add_reason(outcome, "spike");
    if (cleaned.repeated || cleaned.spike) repaired = true;
  };
  note_clean(clean_ring(polygon.outer));
  if (polygon.outer.points_m.size() < 3) {
    add_reason(outcome, "too_few_points");
    return finish(RepairOutcome::dropped);
  }
  for (const auto& hole_in : input.holes) {
    model::Ring2 hole = hole_in;
    note_clean(clean_ring(hole));
    if (hole.points_m.size() < 3 || signed_area_m2(hole) == 0.0) {
      add_reason(outcome, "invalid_hole");  // a hole without area removes nothing
      repaired = true;
      continue;
    }
    polygon.holes.push_back(std::move(hole));
  }
  normalise(polygon);

  const GEOSContextHandle_t h = context.handle();
  GeosGeometryPtr geometry = to_geos(context, polygon);
  char* reason_text = nullptr;
  const char valid = GEOSisValidDetail_r(h, geometry.get(), 0, &reason_text, nullptr);
  if (valid == 2) context.fail("GEOSisValidDetail_r");
  model::MultiPolygon2 parts;
  if (valid == 1) {
    parts.push_back(polygon);  // keep the exact input coordinates
  } else {
    add_reason(outcome, reason_from_geos(reason_text != nullptr ? reason_text : ""));
    repaired = true;
    std::unique_ptr<GEOSMakeValidParams, MakeValidParamsDeleter> params(
        GEOSMakeValidParams_create_r(h), MakeValidParamsDeleter{h});
    if (!params) context.fail("GEOSMakeValidParams_create_r");
    // "structure" keeps the areas of the rings as tagged (a bow-tie becomes its two lobes, a
    // hole stays a hole), where "linework" would toggle areas by parity.
    if (GEOSMakeValidParams_setMethod_r(h, params.get(), GEOS_MAKE_VALID_STRUCTURE) == 0 ||
        GEOSMakeValidParams_setKeepCollapsed_r(h, params.get(), 0) == 0)
      context.fail("GEOSMakeValidParams_set");
    GeosGeometryPtr fixed =
        own(context, GEOSMakeValidWithParams_r(h, geometry.get(), params.get()), "GEOSMakeValidWithParams_r");
    parts = polygons_from_geos(context, fixed.get());
  }
  if (reason_text != nullptr) GEOSFree_r(h, reason_text);

  bool any_area = false, small_parts = false;
  for (auto& part : parts) {
    clean_ring(part.outer);
    for (auto& hole : part.holes) clean_ring(hole);
    if (part.outer.points_m.size() < 3) continue;
    normalise(part);
    const double area = area_m2(part);
    if (area > 0.0) any_area = true;
    if (area > 0.0 && area >= min_area_m2) {
      result.push_back(std::move(part));
    } else if (area > 0.0) {
      small_parts = true;
    }
  }
  if (small_parts && !result.empty()) {
    add_reason(outcome, "small_parts_dropped");
    repaired = true;
  }
  if (result.empty()) {
    add_reason(outcome, any_area ? "below_min_area" : "zero_area");
    return finish(RepairOutcome::dropped);
  }
  return finish(repaired ? RepairOutcome::repaired : RepairOutcome::valid);
}

// ---------------------------------------------------------------------------------------------
// Triangulation

std::vector<Triangle2> triangulate(const GeosContext& context, const model::Polygon2& valid_polygon) {
  GeosGeometryPtr geometry = to_geos(context, valid_polygon);
  GeosGeometryPtr triangles =
      own(context, GEOSConstrainedDelaunayTriangulation_r(context.handle(), geometry.get()),
          "GEOSConstrainedDelaunayTriangulation_r");
  const model::MultiPolygon2 parts = polygons_from_geos(context, triangles.get());
  std::vector<Triangle2> out;
  out.reserve(parts.size());
  for (const auto& part : parts) {
    if (part.outer.points_m.size() != 3) continue;  // GEOS returns triangles only
    Triangle2 t{{part.outer.points_m[0], part.outer.points_m[1], part.outer.points_m[2]}};
    if (area_m2(t) < 0.0) std::swap(t.v[1], t.v[2]);
    out.push_back(t);
  }
  return out;
}

} // namespace ave::world::mesh
