// ISO 8601 times and XML escaping for the exports.
#include "ingest/track_export/track_export.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <cstdint>
#include <limits>
#include <string>

namespace ave::ingest::track_export {
namespace {

constexpr std::int64_t ns_per_s = 1'000'000'000;
constexpr std::int64_t ns_per_ms = 1'000'000;
constexpr std::int64_t s_per_day = 86'400;

// Days since 1970-01-01 of a proleptic Gregorian date, and back (H. Hinnant's civil algorithms):
// exact for every int64 ns time, unlike time_t/gmtime round trips through the C library.
constexpr std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2 ? 1 : 0;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

struct Civil {
  std::int64_t year;
  unsigned month, day;
};

constexpr Civil civil_from_days(std::int64_t z) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const auto doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const std::int64_t y = static_cast<std::int64_t>(yoe) + era * 400;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned m = mp < 10 ? mp + 3 : mp - 9;
  return {y + (m <= 2 ? 1 : 0), m, d};
}

constexpr std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && (a < 0) != (b < 0)) ? q - 1 : q;
}

bool leap_year(std::int64_t y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

unsigned days_in_month(std::int64_t y, unsigned m) {
  static constexpr unsigned days[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return m == 2 && leap_year(y) ? 29 : days[m - 1];
}

void append_utf8(std::string& out, char32_t cp) {
  if (cp < 0x80) {
    out.push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out.push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out.push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out.push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

// Decodes one UTF-8 sequence at text[i]; returns its length, or 0 when it is malformed
// (overlong, surrogate, beyond U+10FFFF, truncated).
std::size_t decode_utf8(std::string_view text, std::size_t i, char32_t& cp) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b0 = byte(i);
  std::size_t len = 0;
  unsigned char lo = 0x80, hi = 0xBF;
  if (b0 < 0x80) {
    cp = b0;
    return 1;
  } else if (b0 >= 0xC2 && b0 <= 0xDF) {
    len = 2;
    cp = b0 & 0x1Fu;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    len = 3;
    cp = b0 & 0x0Fu;
    if (b0 == 0xE0) lo = 0xA0;
    if (b0 == 0xED) hi = 0x9F;  // no UTF-16 surrogates
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    len = 4;
    cp = b0 & 0x07u;
    if (b0 == 0xF0) lo = 0x90;
    if (b0 == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + len > text.size()) return 0;
  for (std::size_t k = 1; k < len; ++k) {
    const unsigned char b = byte(i + k);
    if (b < (k == 1 ? lo : 0x80) || b > (k == 1 ? hi : 0xBF)) return 0;
    cp = (cp << 6) | (b & 0x3Fu);
  }
  return len;
}

bool allowed_in_xml(char32_t cp) {
  return cp == 0x9 || cp == 0xA || cp == 0xD || (cp >= 0x20 && cp <= 0xD7FF) || (cp >= 0xE000 && cp <= 0xFFFD) ||
         (cp >= 0x10000 && cp <= 0x10FFFF);
}

[[noreturn]] void bad_time(std::string_view text, const std::string& why) {
  throw base::core::InputError(std::string(text), "not an ISO 8601 UTC time (YYYY-MM-DDThh:mm:ss[.fff][Z|±hh:mm]): " + why);
}

} // namespace

std::string iso8601_utc_ms(std::int64_t utc_ns) {
  const std::int64_t ms = floor_div(utc_ns, ns_per_ms);
  const std::int64_t s = floor_div(ms, 1000);
  const std::int64_t days = floor_div(s, s_per_day);
  const std::int64_t sod = s - days * s_per_day;
  const Civil c = civil_from_days(days);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", c.year, c.month, c.day, sod / 3600, (sod / 60) % 60,
                     sod % 60, ms - s * 1000);
}

std::int64_t parse_iso8601_utc_ns(std::string_view text) {
  std::size_t pos = 0;
  const auto digits = [&](std::size_t n, const char* what) {
    std::int64_t v = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (pos >= text.size() || text[pos] < '0' || text[pos] > '9') bad_time(text, std::string("expected ") + what);
      v = v * 10 + (text[pos++] - '0');
    }
    return v;
  };
  const auto expect = [&](char ch) {
    if (pos >= text.size() || text[pos] != ch) bad_time(text, fmt::format("expected '{}' at position {}", ch, pos + 1));
    ++pos;
  };
  const std::int64_t year = digits(4, "a 4-digit year");
  expect('-');
  const auto month = static_cast<unsigned>(digits(2, "a 2-digit month"));
  expect('-');
  const auto day = static_cast<unsigned>(digits(2, "a 2-digit day"));
  if (pos >= text.size() || (text[pos] != 'T' && text[pos] != 't')) bad_time(text, "expected 'T' between date and time");
  ++pos;
  const std::int64_t hour = digits(2, "a 2-digit hour");
  expect(':');
  const std::int64_t minute = digits(2, "2-digit minutes");
  expect(':');
  const std::int64_t second = digits(2, "2-digit seconds");
  std::int64_t frac_ns = 0;
  if (pos < text.size() && text[pos] == '.') {
    ++pos;
    std::int64_t scale = ns_per_s;
    std::size_t n = 0;
    while (pos < text.size() && text[pos] >= '0' && text[pos] <= '9') {
      if (++n > 9) bad_time(text, "more than 9 fractional digits");
      scale /= 10;
      frac_ns += (text[pos++] - '0') * scale;
    }
    if (n == 0) bad_time(text, "no digits after '.'");
  }
  std::int64_t offset_s = 0;
  if (pos < text.size() && (text[pos] == 'Z' || text[pos] == 'z')) {
    ++pos;
  } else if (pos < text.size() && (text[pos] == '+' || text[pos] == '-')) {
    const int sign = text[pos++] == '+' ? 1 : -1;
    const std::int64_t oh = digits(2, "a 2-digit offset hour");
    expect(':');
    const std::int64_t om = digits(2, "2-digit offset minutes");
    if (oh > 23 || om > 59) bad_time(text, "offset out of range");
    offset_s = sign * (oh * 3600 + om * 60);
  } else {
    bad_time(text, "no time zone: end with 'Z' or an offset such as +01:00");
  }
  if (pos != text.size()) bad_time(text, "trailing characters");
  if (month < 1 || month > 12) bad_time(text, "month out of range");
  if (day < 1 || day > days_in_month(year, month)) bad_time(text, "day out of range");
  if (hour > 23 || minute > 59 || second > 59) bad_time(text, "time of day out of range (no leap seconds)");
  const std::int64_t s = days_from_civil(year, month, day) * s_per_day + hour * 3600 + minute * 60 + second - offset_s;
  // int64 ns spans 1677-09-21 .. 2262-04-11.
  constexpr std::int64_t max_s = std::numeric_limits<std::int64_t>::max() / ns_per_s - 1;
  if (s > max_s || s < -max_s) bad_time(text, "outside the years 1678..2261 that int64 nanoseconds hold");
  return s * ns_per_s + frac_ns;
}

std::string xml_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  std::size_t i = 0;
  while (i < text.size()) {
    char32_t cp = 0;
    const std::size_t len = decode_utf8(text, i, cp);
    if (len == 0 || !allowed_in_xml(cp)) {
      append_utf8(out, U'\uFFFD');
      i += len == 0 ? 1 : len;
      continue;
    }
    switch (cp) {
      case U'&': out += "&amp;"; break;
      case U'<': out += "&lt;"; break;
      case U'>': out += "&gt;"; break;
      case U'"': out += "&quot;"; break;
      case U'\'': out += "&apos;"; break;
      // Character references keep these through attribute-value normalisation.
      case U'\t': out += "&#9;"; break;
      case U'\n': out += "&#10;"; break;
      case U'\r': out += "&#13;"; break;
      default: out.append(text.substr(i, len));
    }
    i += len;
  }
  return out;
}

} // namespace ave::ingest::track_export
