#pragma once
// Overpass API JSON -> an osmium buffer of nodes, ways and relations, so that JSON takes the same
// assembly path as PBF and XML.
#include "osmium_includes.hpp"

#include <cstddef>
#include <string>

namespace ave::world::osm::detail {

struct OverpassBuffer {
  osmium::memory::Buffer buffer{1024 * 1024, osmium::memory::Buffer::auto_grow::yes};
  std::size_t malformed_elements = 0;  // elements without a usable type or id, skipped
  std::size_t ways_from_member_geometry = 0;  // member ways known only from `out geom` geometry
};

// Parses `text` (Overpass `out geom;` or `out body; >; out skel qt;` JSON). The buffer holds
// nodes, then ways, then relations, each sorted by id and without duplicates (Overpass repeats an
// element that several output statements select; their data is merged). Positions out of lon/lat
// range are kept as defined-but-invalid locations, so the reader counts them like XML's.
// Throws ave::base::core::InputError(input_name, ...) for invalid JSON, a missing "elements" array, or a
// server "remark" reporting an error (the response would be incomplete).
OverpassBuffer overpass_json_to_buffer(const std::string& text, const std::string& input_name);

} // namespace ave::world::osm::detail
