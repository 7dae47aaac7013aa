#pragma once
// The "key=value" text form that the fusion modules' option structs print and parse, so that a
// run can record exactly the parameters it used and a later run can read them back.
// One entry per line; blanks around key and value are ignored; '#' starts a comment.
#include <cstdint>
#include <string>
#include <vector>

namespace ave::fusion::clock {

struct KeyValue {
  std::string key;
  std::string value;
  int line = 0;  // 1-based, for error messages
};

// Splits `text` into entries. Throws ave::base::core::InputError naming `source` for a non-empty line
// without '=' or with an empty key.
std::vector<KeyValue> parse_key_values(const std::string& text, const std::string& source);

// Typed values; each throws ave::base::core::InputError naming `source`, the line and the key when the
// value is not a complete, finite number of the type (bool: true/false/1/0).
double parse_double(const KeyValue& kv, const std::string& source);
std::int64_t parse_int64(const KeyValue& kv, const std::string& source);
bool parse_bool(const KeyValue& kv, const std::string& source);
// Throws ave::base::core::InputError for a key no option struct knows.
[[noreturn]] void throw_unknown_key(const KeyValue& kv, const std::string& source);

// Doubles printed with 17 significant digits, so that parse(to_string()) is exact.
std::string format_double(double v);

} // namespace ave::fusion::clock
