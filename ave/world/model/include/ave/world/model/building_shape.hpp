#pragma once
// The 3D shape of one building or building:part as Simple 3D Buildings describes it
// (https://wiki.openstreetmap.org/wiki/Simple_3D_Buildings), interpreted from OSM tags.
#include <array>
#include <compare>
#include <cstdint>
#include <string_view>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ave::world::model {

using Tags = std::map<std::string, std::string>;

enum class RoofShape {
  flat, skillion, gabled, half_hipped, hipped, pyramidal, dome, onion, round, gambrel,
  mansard, saltbox, cone
};
std::string_view to_string(RoofShape shape);

// Where the height came from, so a viewer or a report can tell tagged data from defaults.
enum class HeightSource { tagged_height, levels, default_for_type };

enum class RoofOrientation { along, across };  // ridge along or across the longest side

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
  auto operator<=>(const Rgb8&) const = default;
};

struct BuildingShape {
  double min_height_m = 0.0;   // bottom of the volume above the building's ground, metres
  double height_m = 0.0;       // top of the roof above the building's ground, metres
  double roof_height_m = 0.0;  // from the eaves to the top of the roof, metres (0 for flat)
  RoofShape roof_shape = RoofShape::flat;
  // Compass direction the roof slope faces (downhill), radians clockwise from true north;
  // from roof:direction. nullopt: chosen from the footprint's longest side.
  std::optional<double> roof_direction_rad;
  RoofOrientation roof_orientation = RoofOrientation::along;
  HeightSource height_source = HeightSource::default_for_type;
  std::optional<Rgb8> building_colour;  // building:colour / colour
  std::optional<Rgb8> roof_colour;      // roof:colour
  std::string building_material;        // building:material, as tagged
  std::string roof_material;            // roof:material, as tagged
  // Tag values that could not be understood, as "key=value: why"; the shape uses defaults there.
  std::vector<std::string> warnings;
};

} // namespace ave::world::model
