#pragma once
#include <compare>
#include <cstdint>
#include <string>

namespace ave::world::model {

enum class OsmType : std::uint8_t { node, way, relation };

// The identity of an OSM object; printed as OSM's own short form: "w123", "r456".
struct OsmId {
  OsmType type = OsmType::way;
  std::int64_t id = 0;

  auto operator<=>(const OsmId&) const = default;
  std::string to_string() const;
};

} // namespace ave::world::model
