#pragma once
// Tag value parsers that say why they failed, so interpret_building_tags can write
// "key=value: why" warnings. The public parse_* functions are thin wrappers over these.
#include "ave/world/model/building_shape.hpp"

#include <optional>
#include <string_view>

namespace ave::world::shape::detail {

// A parsed value, or the reason (a string literal, static storage) it could not be parsed.
template <typename T> struct Parsed {
  std::optional<T> value;
  std::string_view why;  // empty when value is set
};

// A non-negative decimal number "12", "12.5", ".5", "12." (digits and at most one '.').
Parsed<double> parse_decimal(std::string_view text);
Parsed<double> parse_length(std::string_view text);
Parsed<model::Rgb8> parse_colour(std::string_view text);
Parsed<double> parse_direction(std::string_view text);

// A CSS/SVG or OSM colour name, already lower-case with blanks, '_' and '-' removed.
std::optional<model::Rgb8> colour_by_name(std::string_view normalised_name);

// The number of CSS3/SVG names in the table (147), for the tests.
std::size_t css_colour_name_count();

} // namespace ave::world::shape::detail
