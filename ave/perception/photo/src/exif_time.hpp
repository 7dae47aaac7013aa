#pragma once
// Parsing of the EXIF and XMP date/time spellings into int64 ns (private to ave_photo).
#include <cstdint>
#include <optional>
#include <string_view>

namespace ave::perception::photo::detail {

// What EXIF and XMP text values are trimmed of (ave::base::core::trim): NUL padding and the blanks of
// std::isspace in the "C" locale, which AVE never changes.
inline constexpr std::string_view kExifBlanks{"\0 \t\n\v\f\r", 7};

// Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's days_from_civil).
std::int64_t days_from_civil(int year, unsigned month, unsigned day);

// A date and time with an optional fraction and zone, as read from text.
struct ParsedDateTime {
  std::int64_t local_ns = 0;              // wall clock as written, ns since 1970-01-01T00:00 of that clock
  std::optional<int> utc_offset_min;      // when the text carried a zone ("Z", "+02:00")
  bool has_fraction = false;
};

// "YYYY:MM:DD HH:MM:SS" (EXIF) or "YYYY-MM-DDTHH:MM[:SS[.fff]][Z|+HH:MM]" (XMP, ISO 8601), with
// either separator. Returns nullopt for anything else, including out-of-range fields and the
// "0000:00:00 00:00:00" / blank placeholders cameras write when the clock was never set.
std::optional<ParsedDateTime> parse_date_time(std::string_view text);
// "YYYY:MM:DD" (GPSDateStamp; some writers use '-') -> days since 1970-01-01.
std::optional<std::int64_t> parse_date_days(std::string_view text);
// SubSecTime: decimal digits that are the fraction of a second ("550" = 0.55 s) -> ns.
std::optional<std::int64_t> parse_subsec_ns(std::string_view text);
// OffsetTime: "+HH:MM" or "-HH:MM" -> minutes east of UTC, |offset| <= 14 h.
std::optional<int> parse_utc_offset_min(std::string_view text);
// ns since the Unix epoch -> "YYYY-MM-DDTHH:MM:SS[.fff...]" plus `suffix` (e.g. "Z"); the fraction
// keeps as many digits as are non-zero, up to 9.
std::string format_iso8601(std::int64_t ns, std::string_view suffix);

}  // namespace ave::perception::photo::detail
