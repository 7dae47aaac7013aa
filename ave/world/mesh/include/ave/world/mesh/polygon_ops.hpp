#pragma once
// Footprint repair and triangulation on top of GEOS's reentrant C API. Every call takes the
// GeosContext explicitly: GEOS keeps no global state here, so threads can each own a context.
#include "ave/world/model/geometry.hpp"

#include <Eigen/Core>

#include <array>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

// Forward declarations compatible with geos_c.h's typedefs, so that this header does not pull
// GEOS's C header (and its non-reentrant API) into every user.
struct GEOSContextHandle_HS;
struct GEOSGeom_t;

namespace ave::world::mesh {

// A GEOS operation that failed inside GEOS (its error message is in what()).
class GeosError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// An owned GEOS context (GEOS_init_r / GEOS_finish_r). Non-copyable, movable. GEOS reports
// errors through a handler; the context captures the last message so that a failing call can
// be turned into a GeosError naming the operation. Not thread-safe: one context per thread.
class GeosContext {
public:
  GeosContext();
  ~GeosContext();
  GeosContext(const GeosContext&) = delete;
  GeosContext& operator=(const GeosContext&) = delete;
  GeosContext(GeosContext&&) noexcept;
  GeosContext& operator=(GeosContext&&) noexcept;

  GEOSContextHandle_HS* handle() const;
  // The last message GEOS reported on this context ("" if none), and forgetting it.
  const std::string& last_error() const;
  void clear_error() const;
  // Throws GeosError("<operation>: <last GEOS message>").
  [[noreturn]] void fail(const std::string& operation) const;

private:
  struct State;
  std::unique_ptr<State> state_;
};

// Deletes a GEOS geometry with the context that made it.
struct GeosGeometryDeleter {
  GEOSContextHandle_HS* handle = nullptr;
  void operator()(GEOSGeom_t* geometry) const noexcept;
};
using GeosGeometryPtr = std::unique_ptr<GEOSGeom_t, GeosGeometryDeleter>;

// Takes ownership of `geometry` (as GEOS returned it); throws GeosError naming `operation`
// when it is null, i.e. when the GEOS call failed.
GeosGeometryPtr own(const GeosContext& context, GEOSGeom_t* geometry, const std::string& operation);

// Conversions between AVE's polygons and GEOS polygons (closing points added / removed).
// to_geos throws GeosError when GEOS rejects the rings (e.g. fewer than 3 distinct points).
GeosGeometryPtr to_geos(const GeosContext& context, const model::Polygon2& polygon);
// Every polygonal part of `geometry` (Polygon, MultiPolygon, or polygons inside a collection);
// other parts (points, lines) are ignored.
model::MultiPolygon2 polygons_from_geos(const GeosContext& context, const GEOSGeom_t* geometry);

// What make_valid did with one input polygon.
struct RepairOutcome {
  enum Kind { valid, repaired, dropped } kind = valid;
  // Why it was repaired or dropped: "repeated_points", "wrong_orientation", "self_intersection",
  // "invalid_hole", "too_few_points", "zero_area", "nan_coordinate", "small_parts_dropped";
  // several reasons are joined with ','. Empty when valid.
  std::string reason;
};

// A valid version of `input` in metres: removes repeated points, normalises the orientation
// (outer rings CCW, holes CW), runs GEOS MakeValid (structure method) when the polygon is
// invalid, and returns the polygonal parts whose area is >= min_area_m2 (>= 0), normalised the
// same way. An input that cannot be repaired (NaN/inf coordinates, fewer than 3 distinct points,
// no area) gives an empty result with kind == dropped and its reason. `outcome` may be null.
// Never throws for bad coordinates; throws GeosError only when GEOS itself fails.
model::MultiPolygon2 make_valid(const GeosContext& context, const model::Polygon2& input, double min_area_m2,
                         RepairOutcome* outcome);

// Signed area of a ring by the shoelace formula, m² (positive for counter-clockwise).
double signed_area_m2(const model::Ring2& ring);
// Area of a polygon, m²: |outer| minus the |holes|, whatever their orientation.
double area_m2(const model::Polygon2& polygon);

struct Triangle2 {
  std::array<Eigen::Vector2d, 3> v;  // counter-clockwise, metres
};
double area_m2(const Triangle2& triangle);  // signed, positive for counter-clockwise

// Constrained Delaunay triangulation of a valid polygon (holes allowed), from GEOS. Uses only
// the polygon's own vertices (no Steiner points), every one of them, so triangulations of
// polygons that share edges meet without T-junctions. Triangles are counter-clockwise and cover
// the polygon exactly (the areas sum to area_m2). Throws GeosError if GEOS fails: on invalid
// input, and (GEOS 3.11) on a hole that touches the outer ring, which GEOS cannot join to it;
// build_volume_mesh cuts such polygons first.
std::vector<Triangle2> triangulate(const GeosContext& context, const model::Polygon2& valid_polygon);

} // namespace ave::world::mesh
