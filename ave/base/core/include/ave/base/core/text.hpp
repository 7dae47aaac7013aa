#pragma once
// Small text helpers for AVE's line-oriented readers (key=value options, Darknet cfg files,
// MOTChallenge text, EXIF strings, OSM tag values).
#include <string_view>

namespace ave::base::core {

// Blanks that trim() removes by default: space, tab, CR, LF.
inline constexpr std::string_view kBlanks = " \t\r\n";

// `text` without its leading and trailing characters from `blanks`. A view into `text`: copy it
// (std::string(trim(...))) before the text it views goes away. All blank: an empty view at the end.
constexpr std::string_view trim(std::string_view text, std::string_view blanks = kBlanks) {
  const std::size_t first = text.find_first_not_of(blanks);
  if (first == std::string_view::npos) return text.substr(text.size());
  const std::size_t last = text.find_last_not_of(blanks);
  return text.substr(first, last - first + 1);
}

} // namespace ave::base::core
