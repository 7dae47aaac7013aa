#pragma once
// Reading building footprints from OpenStreetMap data: PBF, XML (plain, .gz, .bz2) and Overpass API
// JSON all go through one pipeline (libosmium's multipolygon assembler), so the same data gives the
// same features whatever the format. Coordinates stay geographic (WGS84 degrees); projecting them
// into the world frame is the caller's job.
#include "ave/world/model/building_shape.hpp"
#include "ave/world/model/osm_id.hpp"

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ave::world::osm {

// A WGS84 position, degrees: lon in [-180, 180], lat in [-90, 90].
struct LonLat {
  double lon_deg = 0.0;
  double lat_deg = 0.0;
  auto operator<=>(const LonLat&) const = default;
};

// A ring of positions; the closing point is NOT repeated. Orientation is as the source data
// gives it (not normalised); consecutive duplicate points are removed.
struct GeoRing {
  std::vector<LonLat> points;
};

struct GeoPolygon {
  GeoRing outer;
  std::vector<GeoRing> holes;
};

// A lon/lat box, degrees. Boxes crossing the antimeridian are not supported (west > east is invalid).
struct GeoBounds {
  double west_deg = 0.0;
  double south_deg = 0.0;
  double east_deg = 0.0;
  double north_deg = 0.0;

  // True when all values are finite, in range, west <= east and south <= north.
  bool valid() const;
  // True when the boxes share at least one point (touching edges count).
  bool intersects(const GeoBounds& other) const;
  // Grows the box to include `p` (an invalid/default box becomes the point's box when `first`).
  void extend(const LonLat& p);
};

// One building or building:part, from a closed way or a multipolygon relation.
struct OsmFeature {
  model::OsmId id;              // the OSM way or relation (not osmium's area id)
  bool is_part = false;  // building:part (true) or building (false)
  model::Tags tags;             // the object's own tags, as tagged
  std::vector<GeoPolygon> polygons;  // the multipolygon's parts; at least one, each outer >= 3 points
  // osmium's assembler rejected the geometry (self-intersection, unclosed ring, ...): `polygons`
  // hold the raw rings (the way's nodes, or the relation's member ways joined end to end where
  // they meet) for a downstream repair (GEOS MakeValid). `repair_reason` says why.
  bool needs_repair = false;
  std::string repair_reason;
};

struct OsmReadOptions {
  // Keep only features whose lon/lat bounds intersect this box; others count as "outside_bbox".
  std::optional<GeoBounds> bbox;
};

struct OsmReadResult {
  std::vector<OsmFeature> buildings;  // sorted by id
  std::vector<OsmFeature> parts;      // sorted by id
  // Tagged objects that gave no feature, reason -> count. Reasons: "missing_nodes" (a node is not
  // in the file), "invalid_coordinates" (a node outside lon/lat range), "too_few_nodes" (< 3
  // distinct positions), "missing_member_ways", "no_outer_ring", "not_multipolygon_relation"
  // (e.g. type=building), "outer_way_of_relation" (a way that is an outer member of a
  // multipolygon of the same kind: the relation stands for it), "outside_bbox",
  // "malformed_element" (Overpass JSON element without id/type).
  std::map<std::string, std::size_t> skipped;
  // Features kept with needs_repair, reason -> count ("unclosed_way", "self_intersection", ...).
  std::map<std::string, std::size_t> repaired;
  // Every problem osmium's assembler reported, by type (an object may report several).
  std::map<std::string, std::size_t> assembler_problems;
  // Ways skipped as "outer_way_of_relation", way id -> the relation that represents it.
  std::map<model::OsmId, model::OsmId> outer_ways_merged;
  std::size_t building_objects = 0;  // ways and relations tagged building=* (not "no")
  std::size_t part_objects = 0;      // ways and relations tagged building:part=* (not "no")
  std::optional<GeoBounds> bounds;   // of the kept features; nullopt when none was kept
  double read_s = 0.0;      // wall clock spent decoding the file (both passes), seconds
  double assemble_s = 0.0;  // wall clock spent assembling polygons and fallback rings, seconds
};

// Reads buildings and building:parts from `file`. The format is taken from the content (PBF, XML,
// gzip/bzip2-compressed XML, JSON), else from the extension (.osm.pbf, .pbf, .osm, .xml,
// .osm.gz, .osm.bz2, .opl, .o5m, .json). JSON is Overpass API output, either `out geom;` or
// `out body; >; out skel qt;`.
// Throws ave::base::core::InputError naming the file when it is missing, empty, truncated or malformed (with
// osmium's or the JSON parser's message); a file that cannot be read whole never gives a partial
// result. Out-of-range coordinates are counted per object ("invalid_coordinates"); a coordinate
// that is not a number at all ("nan" in XML) makes osmium reject the whole file (InputError).
// Objects that cannot be used are counted in `skipped` by reason; invariant:
// building_objects + part_objects == buildings.size() + parts.size() + sum(skipped) - skipped
// ["malformed_element"]. Throws InputError("bbox", ...) when options.bbox is not valid().
OsmReadResult read_osm_buildings(const std::filesystem::path& file, const OsmReadOptions& options = {});

// An Overpass QL query for all ways and relations tagged building or building:part inside `bbox`,
// with their member ways and nodes (`out body; >; out skel qt;`), JSON output, server timeout
// `server_timeout_s` seconds (1..3600). Throws std::invalid_argument for an invalid box.
std::string overpass_query_for_buildings(const GeoBounds& bbox, int server_timeout_s = 180);

// POSTs `query` (as form field data=...) to an Overpass API endpoint such as
// "https://overpass-api.de/api/interpreter" and returns the response body. `timeout_s` (> 0)
// bounds the whole transfer. Throws ave::base::core::InputError(endpoint_url, ...) when the connection fails,
// times out, or the HTTP status is not 200 (the message holds the status and the start of the body).
std::string fetch_overpass(const std::string& endpoint_url, const std::string& query, double timeout_s);

} // namespace ave::world::osm
