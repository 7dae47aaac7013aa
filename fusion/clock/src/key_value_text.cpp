#include "fusion/clock/key_value_text.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/text.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <sstream>

namespace ave::fusion::clock {
namespace {

// Blanks around keys and values (lines come from getline(), so they hold no LF).
constexpr std::string_view kLineBlanks = " \t\r";

[[noreturn]] void bad_value(const KeyValue& kv, const std::string& source, const char* expected) {
  throw base::core::InputError(source, fmt::format("line {}: {} = '{}' is not {}", kv.line, kv.key, kv.value, expected));
}

} // namespace

std::vector<KeyValue> parse_key_values(const std::string& text, const std::string& source) {
  std::vector<KeyValue> out;
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  while (std::getline(in, raw)) {
    ++line;
    const auto hash = raw.find('#');
    const std::string content(base::core::trim(hash == std::string::npos ? raw : raw.substr(0, hash), kLineBlanks));
    if (content.empty()) continue;
    const auto eq = content.find('=');
    if (eq == std::string::npos) throw base::core::InputError(source, fmt::format("line {}: expected key=value", line));
    KeyValue kv{std::string(base::core::trim(std::string_view(content).substr(0, eq), kLineBlanks)),
                std::string(base::core::trim(std::string_view(content).substr(eq + 1), kLineBlanks)), line};
    if (kv.key.empty()) throw base::core::InputError(source, fmt::format("line {}: empty key", line));
    out.push_back(std::move(kv));
  }
  return out;
}

double parse_double(const KeyValue& kv, const std::string& source) {
  // std::from_chars for double is locale-independent, unlike strtod.
  double v = 0.0;
  const char* b = kv.value.data();
  const char* e = b + kv.value.size();
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e || !std::isfinite(v)) bad_value(kv, source, "a finite number");
  return v;
}

std::int64_t parse_int64(const KeyValue& kv, const std::string& source) {
  std::int64_t v = 0;
  const char* b = kv.value.data();
  const char* e = b + kv.value.size();
  const auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e) bad_value(kv, source, "an integer");
  return v;
}

bool parse_bool(const KeyValue& kv, const std::string& source) {
  if (kv.value == "true" || kv.value == "1") return true;
  if (kv.value == "false" || kv.value == "0") return false;
  bad_value(kv, source, "true or false");
}

void throw_unknown_key(const KeyValue& kv, const std::string& source) {
  throw base::core::InputError(source, fmt::format("line {}: unknown key '{}'", kv.line, kv.key));
}

std::string format_double(double v) { return fmt::format("{:.17g}", v); }

} // namespace ave::fusion::clock
