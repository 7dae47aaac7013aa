// Tag value parsers. They are strict on purpose: a value that could mean two things ("1,5",
// "12;15") is rejected with a reason instead of guessed, and the caller falls back to defaults
// with a warning that names the value, so bad data is visible in the build statistics.
#include "parse.hpp"

#include "ave/base/core/text.hpp"
#include "ave/world/shape/s3db_tags.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <string>

namespace ave::world::shape::detail {
namespace {

constexpr char ascii_lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

bool is_digit(char c) { return c >= '0' && c <= '9'; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (ascii_lower(a[i]) != ascii_lower(b[i])) return false;
  return true;
}

// Length of the leading run of digits and '.', the only characters of a number we accept.
std::size_t number_prefix(std::string_view text) {
  std::size_t n = 0;
  while (n < text.size() && (is_digit(text[n]) || text[n] == '.')) ++n;
  return n;
}

// Why `text` (which does not start with a number) is not a length or a count.
std::string_view why_not_number(std::string_view text) {
  if (text.empty()) return "empty value";
  if (text.front() == '-') return "negative";
  if (text.front() == '+') return "a sign is not allowed";
  return "not a number";
}

struct Unit {
  std::string_view name;
  double metres;
};

// Units seen on OSM heights. Miles, yards and the like never describe a building and are
// rejected rather than silently accepted.
constexpr std::array kUnits{
    Unit{"m", 1.0},        Unit{"metre", 1.0},   Unit{"metres", 1.0},   Unit{"meter", 1.0},
    Unit{"meters", 1.0},   Unit{"km", 1000.0},   Unit{"cm", 0.01},      Unit{"mm", 0.001},
    Unit{"ft", 0.3048},    Unit{"feet", 0.3048}, Unit{"foot", 0.3048},  Unit{"in", 0.0254},
    Unit{"inch", 0.0254},  Unit{"inches", 0.0254},
};

constexpr double kFoot_m = 0.3048;
constexpr double kInch_m = 0.0254;

// Imperial "F'", "F' I\"" or "F'I\"" after the feet number `feet`; `rest` starts after the '.
Parsed<double> parse_feet_inches(double feet, std::string_view rest) {
  rest = base::core::trim(rest);
  if (rest.empty()) return {feet * kFoot_m, {}};
  const std::size_t n = number_prefix(rest);
  if (n == 0) return {std::nullopt, "expected inches after feet"};
  const auto inches = parse_decimal(rest.substr(0, n));
  if (!inches.value) return {std::nullopt, inches.why};
  if (base::core::trim(rest.substr(n)) != "\"") return {std::nullopt, "expected '\"' after inches"};
  if (*inches.value >= 12.0) return {std::nullopt, "inches must be below 12"};
  return {feet * kFoot_m + *inches.value * kInch_m, {}};
}

struct Compass {
  std::string_view name;
  double degrees;
};

constexpr std::array kCompass{
    Compass{"N", 0.0},     Compass{"NNE", 22.5},  Compass{"NE", 45.0},  Compass{"ENE", 67.5},
    Compass{"E", 90.0},    Compass{"ESE", 112.5}, Compass{"SE", 135.0}, Compass{"SSE", 157.5},
    Compass{"S", 180.0},   Compass{"SSW", 202.5}, Compass{"SW", 225.0}, Compass{"WSW", 247.5},
    Compass{"W", 270.0},   Compass{"WNW", 292.5}, Compass{"NW", 315.0}, Compass{"NNW", 337.5},
};

std::optional<int> hex_digit(char c) {
  if (is_digit(c)) return c - '0';
  const char l = ascii_lower(c);
  if (l >= 'a' && l <= 'f') return l - 'a' + 10;
  return std::nullopt;
}

} // namespace

Parsed<double> parse_decimal(std::string_view text) {
  text = base::core::trim(text);
  const std::size_t n = number_prefix(text);
  if (n == 0) return {std::nullopt, why_not_number(text)};
  if (n != text.size()) {
    if (text[n] == ',') return {std::nullopt, "comma decimal separator (OSM uses '.')"};
    return {std::nullopt, "not a number"};
  }
  const std::string_view digits = text.substr(0, n);
  if (digits == "." || digits.find('.') != digits.rfind('.')) return {std::nullopt, "not a number"};
  double value = 0.0;
  // from_chars never reads a sign or an exponent here (the prefix holds neither); "fixed" keeps
  // it from accepting hex or "inf".
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value,
                                         std::chars_format::fixed);
  if (ec == std::errc::result_out_of_range || !std::isfinite(value)) return {std::nullopt, "out of range"};
  if (ec != std::errc{} || end != digits.data() + digits.size()) return {std::nullopt, "not a number"};
  return {value, {}};
}

Parsed<double> parse_length(std::string_view text) {
  text = base::core::trim(text);
  if (text.find(';') != std::string_view::npos) return {std::nullopt, "several values"};
  const std::size_t n = number_prefix(text);
  if (n == 0) return {std::nullopt, why_not_number(text)};
  const auto number = parse_decimal(text.substr(0, n));
  if (!number.value) return number;
  const std::string_view rest = base::core::trim(text.substr(n));
  if (rest.empty()) return number;  // S3DB: a bare number is metres
  if (rest.front() == ',') return {std::nullopt, "comma decimal separator (OSM uses '.')"};
  if (rest.front() == '\'') return parse_feet_inches(*number.value, rest.substr(1));
  if (rest == "\"") return {*number.value * kInch_m, {}};
  for (const Unit& unit : kUnits)
    if (iequals(rest, unit.name)) return {*number.value * unit.metres, {}};
  return {std::nullopt, "unknown unit"};
}

Parsed<model::Rgb8> parse_colour(std::string_view text) {
  text = base::core::trim(text);
  if (text.empty()) return {std::nullopt, "empty value"};
  if (text.front() == '#') {
    const std::string_view hex = text.substr(1);
    if (hex.size() != 3 && hex.size() != 6) return {std::nullopt, "not #rgb or #rrggbb"};
    std::array<int, 6> d{};
    for (std::size_t i = 0; i < hex.size(); ++i) {
      const auto v = hex_digit(hex[i]);
      if (!v) return {std::nullopt, "not a hexadecimal digit"};
      d[i] = *v;
    }
    // #rgb is #rrggbb with each digit doubled (CSS), i.e. 0xF -> 0xFF.
    const auto channel = [&](std::size_t i) {
      return hex.size() == 3 ? static_cast<std::uint8_t>(d[i] * 17)
                             : static_cast<std::uint8_t>(d[2 * i] * 16 + d[2 * i + 1]);
    };
    return {model::Rgb8{channel(0), channel(1), channel(2)}, {}};
  }
  // OSM mappers write CSS names with blanks, '_' or '-' ("light grey", "dark_red"); CSS names
  // never contain them, so dropping them is unambiguous.
  std::string name;
  name.reserve(text.size());
  for (const char c : text)
    if (c != ' ' && c != '_' && c != '-') name.push_back(ascii_lower(c));
  if (auto rgb = colour_by_name(name)) return {rgb, {}};
  return {std::nullopt, "unknown colour"};
}

Parsed<double> parse_direction(std::string_view text) {
  text = base::core::trim(text);
  for (const Compass& point : kCompass)
    if (iequals(text, point.name)) return {point.degrees * std::numbers::pi / 180.0, {}};
  bool negative = false;
  if (!text.empty() && text.front() == '-') {
    negative = true;
    text.remove_prefix(1);
  }
  constexpr std::string_view kDegreeSign = "\xC2\xB0";  // UTF-8 U+00B0
  if (text.ends_with(kDegreeSign)) text.remove_suffix(kDegreeSign.size());
  const auto degrees = parse_decimal(text);
  if (!degrees.value) {
    if (degrees.why == "not a number") return {std::nullopt, "not a compass point or degrees"};
    return degrees;
  }
  double wrapped = std::fmod(negative ? -*degrees.value : *degrees.value, 360.0);
  if (wrapped < 0.0) wrapped += 360.0;
  double rad = wrapped * std::numbers::pi / 180.0;
  // -1e-17 wraps to 360 - tiny, which rounds to exactly 2*pi: keep the half-open range.
  if (rad >= 2.0 * std::numbers::pi) rad = 0.0;
  return {rad, {}};
}

} // namespace ave::world::shape::detail

namespace ave::world::shape {

std::optional<double> parse_length_m(std::string_view value) { return detail::parse_length(value).value; }
std::optional<model::Rgb8> parse_colour(std::string_view value) { return detail::parse_colour(value).value; }
std::optional<double> parse_direction_rad(std::string_view value) {
  return detail::parse_direction(value).value;
}

} // namespace ave::world::shape
