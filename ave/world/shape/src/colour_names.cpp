// The colour names parse_colour knows: the CSS Color Module Level 3 list
// (section 4.3, "extended color keywords", the same 147 names as SVG 1.1) plus OSM spellings.
#include "parse.hpp"

#include <algorithm>
#include <array>
#include <cstdint>

namespace ave::world::shape::detail {
namespace {

struct NamedColour {
  std::string_view name;  // lower case, no blanks
  std::uint32_t rgb;      // 0xRRGGBB
  bool css;               // false: an OSM name CSS lacks
};

// Sorted by name for binary search (checked below). The non-CSS rows are values often seen on
// OSM buildings (taginfo) that renderers otherwise drop: cream and terracotta plaster, sand and
// ochre stone, brown shades.
constexpr std::array kColours{
    NamedColour{"aliceblue", 0xF0F8FF, true},
    NamedColour{"antiquewhite", 0xFAEBD7, true},
    NamedColour{"aqua", 0x00FFFF, true},
    NamedColour{"aquamarine", 0x7FFFD4, true},
    NamedColour{"azure", 0xF0FFFF, true},
    NamedColour{"beige", 0xF5F5DC, true},
    NamedColour{"bisque", 0xFFE4C4, true},
    NamedColour{"black", 0x000000, true},
    NamedColour{"blanchedalmond", 0xFFEBCD, true},
    NamedColour{"blue", 0x0000FF, true},
    NamedColour{"blueviolet", 0x8A2BE2, true},
    NamedColour{"brown", 0xA52A2A, true},
    NamedColour{"burlywood", 0xDEB887, true},
    NamedColour{"cadetblue", 0x5F9EA0, true},
    NamedColour{"chartreuse", 0x7FFF00, true},
    NamedColour{"chocolate", 0xD2691E, true},
    NamedColour{"coral", 0xFF7F50, true},
    NamedColour{"cornflowerblue", 0x6495ED, true},
    NamedColour{"cornsilk", 0xFFF8DC, true},
    NamedColour{"cream", 0xFFFDD0, false},
    NamedColour{"crimson", 0xDC143C, true},
    NamedColour{"cyan", 0x00FFFF, true},
    NamedColour{"darkblue", 0x00008B, true},
    NamedColour{"darkbrown", 0x654321, false},
    NamedColour{"darkcyan", 0x008B8B, true},
    NamedColour{"darkgoldenrod", 0xB8860B, true},
    NamedColour{"darkgray", 0xA9A9A9, true},
    NamedColour{"darkgreen", 0x006400, true},
    NamedColour{"darkgrey", 0xA9A9A9, true},
    NamedColour{"darkkhaki", 0xBDB76B, true},
    NamedColour{"darkmagenta", 0x8B008B, true},
    NamedColour{"darkolivegreen", 0x556B2F, true},
    NamedColour{"darkorange", 0xFF8C00, true},
    NamedColour{"darkorchid", 0x9932CC, true},
    NamedColour{"darkred", 0x8B0000, true},
    NamedColour{"darksalmon", 0xE9967A, true},
    NamedColour{"darkseagreen", 0x8FBC8F, true},
    NamedColour{"darkslateblue", 0x483D8B, true},
    NamedColour{"darkslategray", 0x2F4F4F, true},
    NamedColour{"darkslategrey", 0x2F4F4F, true},
    NamedColour{"darkturquoise", 0x00CED1, true},
    NamedColour{"darkviolet", 0x9400D3, true},
    NamedColour{"deeppink", 0xFF1493, true},
    NamedColour{"deepskyblue", 0x00BFFF, true},
    NamedColour{"dimgray", 0x696969, true},
    NamedColour{"dimgrey", 0x696969, true},
    NamedColour{"dodgerblue", 0x1E90FF, true},
    NamedColour{"firebrick", 0xB22222, true},
    NamedColour{"floralwhite", 0xFFFAF0, true},
    NamedColour{"forestgreen", 0x228B22, true},
    NamedColour{"fuchsia", 0xFF00FF, true},
    NamedColour{"gainsboro", 0xDCDCDC, true},
    NamedColour{"ghostwhite", 0xF8F8FF, true},
    NamedColour{"gold", 0xFFD700, true},
    NamedColour{"goldenrod", 0xDAA520, true},
    NamedColour{"gray", 0x808080, true},
    NamedColour{"green", 0x008000, true},
    NamedColour{"greenyellow", 0xADFF2F, true},
    NamedColour{"grey", 0x808080, true},
    NamedColour{"honeydew", 0xF0FFF0, true},
    NamedColour{"hotpink", 0xFF69B4, true},
    NamedColour{"indianred", 0xCD5C5C, true},
    NamedColour{"indigo", 0x4B0082, true},
    NamedColour{"ivory", 0xFFFFF0, true},
    NamedColour{"khaki", 0xF0E68C, true},
    NamedColour{"lavender", 0xE6E6FA, true},
    NamedColour{"lavenderblush", 0xFFF0F5, true},
    NamedColour{"lawngreen", 0x7CFC00, true},
    NamedColour{"lemonchiffon", 0xFFFACD, true},
    NamedColour{"lightblue", 0xADD8E6, true},
    NamedColour{"lightbrown", 0xB5835A, false},
    NamedColour{"lightcoral", 0xF08080, true},
    NamedColour{"lightcyan", 0xE0FFFF, true},
    NamedColour{"lightgoldenrodyellow", 0xFAFAD2, true},
    NamedColour{"lightgray", 0xD3D3D3, true},
    NamedColour{"lightgreen", 0x90EE90, true},
    NamedColour{"lightgrey", 0xD3D3D3, true},
    NamedColour{"lightpink", 0xFFB6C1, true},
    NamedColour{"lightsalmon", 0xFFA07A, true},
    NamedColour{"lightseagreen", 0x20B2AA, true},
    NamedColour{"lightskyblue", 0x87CEFA, true},
    NamedColour{"lightslategray", 0x778899, true},
    NamedColour{"lightslategrey", 0x778899, true},
    NamedColour{"lightsteelblue", 0xB0C4DE, true},
    NamedColour{"lightyellow", 0xFFFFE0, true},
    NamedColour{"lime", 0x00FF00, true},
    NamedColour{"limegreen", 0x32CD32, true},
    NamedColour{"linen", 0xFAF0E6, true},
    NamedColour{"magenta", 0xFF00FF, true},
    NamedColour{"maroon", 0x800000, true},
    NamedColour{"mediumaquamarine", 0x66CDAA, true},
    NamedColour{"mediumblue", 0x0000CD, true},
    NamedColour{"mediumorchid", 0xBA55D3, true},
    NamedColour{"mediumpurple", 0x9370DB, true},
    NamedColour{"mediumseagreen", 0x3CB371, true},
    NamedColour{"mediumslateblue", 0x7B68EE, true},
    NamedColour{"mediumspringgreen", 0x00FA9A, true},
    NamedColour{"mediumturquoise", 0x48D1CC, true},
    NamedColour{"mediumvioletred", 0xC71585, true},
    NamedColour{"midnightblue", 0x191970, true},
    NamedColour{"mintcream", 0xF5FFFA, true},
    NamedColour{"mistyrose", 0xFFE4E1, true},
    NamedColour{"moccasin", 0xFFE4B5, true},
    NamedColour{"navajowhite", 0xFFDEAD, true},
    NamedColour{"navy", 0x000080, true},
    NamedColour{"ochre", 0xCC7722, false},
    NamedColour{"oldlace", 0xFDF5E6, true},
    NamedColour{"olive", 0x808000, true},
    NamedColour{"olivedrab", 0x6B8E23, true},
    NamedColour{"orange", 0xFFA500, true},
    NamedColour{"orangered", 0xFF4500, true},
    NamedColour{"orchid", 0xDA70D6, true},
    NamedColour{"palegoldenrod", 0xEEE8AA, true},
    NamedColour{"palegreen", 0x98FB98, true},
    NamedColour{"paleturquoise", 0xAFEEEE, true},
    NamedColour{"palevioletred", 0xDB7093, true},
    NamedColour{"papayawhip", 0xFFEFD5, true},
    NamedColour{"peachpuff", 0xFFDAB9, true},
    NamedColour{"peru", 0xCD853F, true},
    NamedColour{"pink", 0xFFC0CB, true},
    NamedColour{"plum", 0xDDA0DD, true},
    NamedColour{"powderblue", 0xB0E0E6, true},
    NamedColour{"purple", 0x800080, true},
    NamedColour{"red", 0xFF0000, true},
    NamedColour{"rosybrown", 0xBC8F8F, true},
    NamedColour{"royalblue", 0x4169E1, true},
    NamedColour{"saddlebrown", 0x8B4513, true},
    NamedColour{"salmon", 0xFA8072, true},
    NamedColour{"sand", 0xC2B280, false},
    NamedColour{"sandybrown", 0xF4A460, true},
    NamedColour{"seagreen", 0x2E8B57, true},
    NamedColour{"seashell", 0xFFF5EE, true},
    NamedColour{"sienna", 0xA0522D, true},
    NamedColour{"silver", 0xC0C0C0, true},
    NamedColour{"skyblue", 0x87CEEB, true},
    NamedColour{"slateblue", 0x6A5ACD, true},
    NamedColour{"slategray", 0x708090, true},
    NamedColour{"slategrey", 0x708090, true},
    NamedColour{"snow", 0xFFFAFA, true},
    NamedColour{"springgreen", 0x00FF7F, true},
    NamedColour{"steelblue", 0x4682B4, true},
    NamedColour{"tan", 0xD2B48C, true},
    NamedColour{"teal", 0x008080, true},
    NamedColour{"terracotta", 0xE2725B, false},
    NamedColour{"thistle", 0xD8BFD8, true},
    NamedColour{"tomato", 0xFF6347, true},
    NamedColour{"turquoise", 0x40E0D0, true},
    NamedColour{"violet", 0xEE82EE, true},
    NamedColour{"wheat", 0xF5DEB3, true},
    NamedColour{"white", 0xFFFFFF, true},
    NamedColour{"whitesmoke", 0xF5F5F5, true},
    NamedColour{"yellow", 0xFFFF00, true},
    NamedColour{"yellowgreen", 0x9ACD32, true},
};

constexpr bool colours_sorted_unique() {
  for (std::size_t i = 1; i < kColours.size(); ++i)
    if (!(kColours[i - 1].name < kColours[i].name)) return false;
  return true;
}
static_assert(colours_sorted_unique(), "kColours must be sorted by name for binary search");

constexpr std::size_t count_css() {
  std::size_t n = 0;
  for (const auto& c : kColours) n += c.css ? 1U : 0U;
  return n;
}
static_assert(count_css() == 147, "CSS3/SVG defines 147 colour names");

} // namespace

std::optional<model::Rgb8> colour_by_name(std::string_view normalised_name) {
  const auto* it = std::lower_bound(kColours.begin(), kColours.end(), normalised_name,
                                    [](const NamedColour& c, std::string_view n) { return c.name < n; });
  if (it == kColours.end() || it->name != normalised_name) return std::nullopt;
  return model::Rgb8{static_cast<std::uint8_t>((it->rgb >> 16) & 0xFFU), static_cast<std::uint8_t>((it->rgb >> 8) & 0xFFU),
              static_cast<std::uint8_t>(it->rgb & 0xFFU)};
}

std::size_t css_colour_name_count() { return count_css(); }

} // namespace ave::world::shape::detail
