#pragma once
// Simple 3D Buildings (https://wiki.openstreetmap.org/wiki/Simple_3D_Buildings): OSM tag values
// -> BuildingShape. Pure functions of the tags; no geometry (the footprint is the mesher's job).
#include "ave/world/model/building_shape.hpp"

#include <optional>
#include <span>
#include <string_view>

namespace ave::world::shape {

// A length tag (height, min_height, roof:height) in metres. Accepts, after trimming blanks:
//   "12", "12.5", ".5"                  plain numbers are metres (S3DB's default unit)
//   "12 m", "12m", "12 metres"/"meter(s)", "3 km", "120 cm", "900 mm"   (units case-insensitive)
//   "40'", "40 ft", "40 feet"/"foot", "12'6\"", "12' 6\"", "6\"", "6 in"/"inch(es)"  (imperial)
// Rejects (nullopt): a comma decimal ("1,5": it may as well be a thousands separator, and OSM
// asks for '.'), signs, exponents, NaN/inf, several values ("12;15"), unknown units, words.
// Zero is accepted (a valid min_height); callers that need a positive length check it.
std::optional<double> parse_length_m(std::string_view value);

// A colour tag (building:colour, colour, roof:colour), case-insensitive: the 147 CSS3/SVG colour
// names, "#rgb", "#rrggbb", and common OSM spellings of them with blanks, '_' or '-' inside
// ("light grey", "light_grey", "dark-red") plus a few OSM names that CSS lacks (cream, terracotta,
// sand, ochre, light brown, dark brown). Anything else (hex without '#', "#rrggbbaa") is nullopt.
std::optional<model::Rgb8> parse_colour(std::string_view value);

// roof:direction: a 16-point compass name ("N", "NNE", ..., "NNW"; case-insensitive) or degrees
// ("225", "22.5", "-45", "225°"). Returns radians clockwise from north in [0, 2*pi).
std::optional<double> parse_direction_rad(std::string_view value);

// The assumptions used when tags are missing. Every length in metres, every one > 0 and finite
// (validate_shape_defaults checks).
struct ShapeDefaults {
  // Height of one storey (building:levels, building:min_level). S3DB and most renderers
  // (OSM Buildings, OSM2World, F4) assume about 3 m.
  double level_height_m = 3.0;
  // Height of one roof storey (roof:levels). S3DB defines no separate value; an attic storey
  // under a pitched roof is about as tall as a full one at its ridge.
  double roof_level_height_m = 3.0;
  // Roof height of a non-flat roof when neither roof:height nor roof:levels is tagged: about one
  // storey, the typical rise of a gabled or hipped roof over a 6-10 m wide house.
  double pitched_roof_height_m = 3.0;
  // When the total height is tagged, a defaulted (untagged) roof takes at most this fraction of
  // the volume, so a 5 m kiosk with roof:shape=gabled does not become all roof. In (0, 1].
  double max_default_roof_fraction = 0.5;
  // building=roof / carport: a roof on posts. Without min_height the volume is only the roof: a
  // slab this thick under the roof's eaves (S3DB: model such roofs with min_height).
  double roof_structure_thickness_m = 0.5;
};

// Throws ave::base::core::InputError("shape defaults", why) when a field is not finite or out of range.
void validate_shape_defaults(const ShapeDefaults& defaults);

// One row of the default table for buildings without height or building:levels.
struct BuildingTypeDefaults {
  std::string_view type;  // the building=* (or building:part=*) value
  double levels;          // storeys above ground, excluding roof storeys
  bool roof_only;         // a roof on posts or walls-less shelter: the volume is the roof slab
};

// The whole table, sorted by type; its reasoning is in building_types.cpp.
std::span<const BuildingTypeDefaults> building_type_defaults();

// The row for `type` (exact, case-sensitive as OSM values are); unknown types get the row of
// "yes", the generic building.
const BuildingTypeDefaults& building_type_defaults_for(std::string_view type);

// Interprets the S3DB tags of one building (is_part = false: its type is building=*) or one
// building:part (is_part = true: its type is building:part=*, or building=* when that is "yes"
// and building=* is tagged too). Never throws for any tags (only for invalid `defaults`, see
// validate_shape_defaults). Guarantees, whatever the tags:
//   0 <= min_height_m < height_m, both finite; 0 <= roof_height_m <= height_m - min_height_m;
//   roof_height_m == 0 for a flat roof.
// Rules (S3DB):
//   height           total height from the ground to the top of the roof (height_source
//                    tagged_height); otherwise building:levels * level height + the roof's height
//                    (source levels); otherwise the type's default levels (default_for_type).
//   min_height       the bottom of the volume; else building:min_level * level height (the level
//                    height is height/levels-derived when height and building:levels are both
//                    tagged, so stacked parts line up); else 0 (a roof-only type: under its roof).
//   roof height      roof:height; else roof:levels * roof level height; else, for a non-flat
//                    roof, ShapeDefaults::pitched_roof_height_m (at most max_default_roof_fraction
//                    of a tagged height). A flat roof's roof:height / roof:levels add to a derived
//                    height (they are storeys), but its roof_height_m is 0.
//   roof:shape       the 13 S3DB shapes (also "half_hipped"); others ("many", "crosspitched")
//                    -> flat with a warning. roof:direction -> roof_direction_rad;
//                    roof:orientation along|across.
//   colours          building:colour, else colour; roof:colour. Materials: building:material and
//                    roof:material as tagged.
// Every tag that cannot be used adds one warning "key=value: why" and a fallback; so do
// inconsistent combinations (min_height >= height, a roof taller than the volume: clamped).
model::BuildingShape interpret_building_tags(const model::Tags& tags, bool is_part,
                                      const ShapeDefaults& defaults = {});

} // namespace ave::world::shape
