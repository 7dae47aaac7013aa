#include "exif_time.hpp"

#include "ave/base/core/text.hpp"

#include <fmt/format.h>

#include <cctype>
#include <string>

namespace ave::perception::photo::detail {
namespace {

constexpr std::int64_t ns_per_s = 1'000'000'000;

// Reads exactly `n` decimal digits at `pos`; advances pos.
std::optional<int> digits(std::string_view s, std::size_t& pos, std::size_t n) {
  if (pos + n > s.size()) return std::nullopt;
  int v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const char c = s[pos + i];
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  pos += n;
  return v;
}

bool expect(std::string_view s, std::size_t& pos, std::string_view one_of) {
  if (pos >= s.size() || one_of.find(s[pos]) == std::string_view::npos) return false;
  ++pos;
  return true;
}

unsigned days_in_month(int y, unsigned m) {
  static constexpr unsigned table[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  return m == 2 && leap ? 29u : table[m - 1];
}

// Year 1800..2200: anything else in a photo is a placeholder or garbage, and the bound keeps
// every later ns computation far from int64 overflow.
std::optional<std::int64_t> date_days(std::string_view s, std::size_t& pos) {
  const auto y = digits(s, pos, 4);
  if (!y || !expect(s, pos, ":-")) return std::nullopt;
  const auto mo = digits(s, pos, 2);
  if (!mo || !expect(s, pos, ":-")) return std::nullopt;
  const auto d = digits(s, pos, 2);
  if (!d) return std::nullopt;
  if (*y < 1800 || *y > 2200 || *mo < 1 || *mo > 12 || *d < 1 ||
      static_cast<unsigned>(*d) > days_in_month(*y, static_cast<unsigned>(*mo)))
    return std::nullopt;
  return days_from_civil(*y, static_cast<unsigned>(*mo), static_cast<unsigned>(*d));
}

std::optional<int> zone(std::string_view s, std::size_t& pos) {
  if (pos < s.size() && s[pos] == 'Z') {
    ++pos;
    return 0;
  }
  const auto rest = s.substr(pos);
  if (rest.size() < 6) return std::nullopt;
  const auto off = parse_utc_offset_min(rest.substr(0, 6));
  if (off) pos += 6;
  return off;
}

}  // namespace

std::int64_t days_from_civil(int year, unsigned month, unsigned day) {
  const int y = year - (month <= 2 ? 1 : 0);
  const int era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (month > 2 ? month - 3 : month + 9) + 2) / 5 + day - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return static_cast<std::int64_t>(era) * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

std::optional<std::int64_t> parse_date_days(std::string_view text) {
  text = base::core::trim(text, kExifBlanks);
  std::size_t pos = 0;
  const auto d = date_days(text, pos);
  if (!d || pos != text.size()) return std::nullopt;
  return d;
}

std::optional<ParsedDateTime> parse_date_time(std::string_view text) {
  text = base::core::trim(text, kExifBlanks);
  std::size_t pos = 0;
  const auto days = date_days(text, pos);
  if (!days || !expect(text, pos, " T")) return std::nullopt;
  const auto h = digits(text, pos, 2);
  if (!h || !expect(text, pos, ":")) return std::nullopt;
  const auto mi = digits(text, pos, 2);
  if (!mi) return std::nullopt;
  int sec = 0;
  std::int64_t frac_ns = 0;
  ParsedDateTime out;
  if (pos < text.size() && text[pos] == ':') {
    ++pos;
    const auto se = digits(text, pos, 2);
    if (!se) return std::nullopt;
    sec = *se;
    if (pos < text.size() && text[pos] == '.') {
      ++pos;
      const std::size_t start = pos;
      while (pos < text.size() && std::isdigit(static_cast<unsigned char>(text[pos]))) ++pos;
      const auto f = parse_subsec_ns(text.substr(start, pos - start));
      if (!f) return std::nullopt;
      frac_ns = *f;
      out.has_fraction = true;
    }
  }
  // 24:00:00 and leap seconds are not written by cameras; treat them as invalid.
  if (*h > 23 || *mi > 59 || sec > 59) return std::nullopt;
  if (pos < text.size()) {
    out.utc_offset_min = zone(text, pos);
    if (!out.utc_offset_min || pos != text.size()) return std::nullopt;
  }
  out.local_ns = ((*days * 24 + *h) * 60 + *mi) * 60 * ns_per_s + sec * ns_per_s + frac_ns;
  return out;
}

std::optional<std::int64_t> parse_subsec_ns(std::string_view text) {
  text = base::core::trim(text, kExifBlanks);
  if (text.empty()) return std::nullopt;
  std::int64_t ns = 0;
  std::int64_t scale = ns_per_s / 10;
  for (const char c : text) {
    if (c < '0' || c > '9') return std::nullopt;
    // Digits beyond 1 ns are below our resolution; they are dropped, not rounded.
    ns += (c - '0') * scale;
    scale /= 10;
  }
  return ns;
}

std::optional<int> parse_utc_offset_min(std::string_view text) {
  text = base::core::trim(text, kExifBlanks);
  if (text.size() != 6 || (text[0] != '+' && text[0] != '-') || text[3] != ':') return std::nullopt;
  std::size_t pos = 1;
  const auto h = digits(text, pos, 2);
  ++pos;
  const auto m = digits(text, pos, 2);
  if (!h || !m || *h > 14 || *m > 59) return std::nullopt;
  const int minutes = *h * 60 + *m;
  return text[0] == '-' ? -minutes : minutes;
}

std::string format_iso8601(std::int64_t ns, std::string_view suffix) {
  std::int64_t secs = ns / ns_per_s;
  std::int64_t frac = ns % ns_per_s;
  if (frac < 0) {
    frac += ns_per_s;
    --secs;
  }
  std::int64_t days = secs / 86400;
  std::int64_t sod = secs % 86400;
  if (sod < 0) {
    sod += 86400;
    --days;
  }
  // civil_from_days (Hinnant).
  const std::int64_t z = days + 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const auto doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned m = mp < 10 ? mp + 3 : mp - 9;
  const std::int64_t y = static_cast<std::int64_t>(yoe) + era * 400 + (m <= 2 ? 1 : 0);
  std::string out = fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}", y, m, d, sod / 3600,
                                (sod / 60) % 60, sod % 60);
  if (frac != 0) {
    std::string f = fmt::format("{:09}", frac);
    while (!f.empty() && f.back() == '0') f.pop_back();
    out += "." + f;
  }
  out += suffix;
  return out;
}

}  // namespace ave::perception::photo::detail
