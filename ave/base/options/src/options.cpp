#include "ave/base/options/options.hpp"

#include "ave/base/core/edit_distance.hpp"
#include "ave/base/core/error.hpp"
#include "ave/base/core/text.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>
#include <sstream>
#include <type_traits>

namespace ave::base::options {

namespace {

constexpr std::string_view kBlanks = " \t\r";

std::string format_number(double v) { return fmt::format("{:.17g}", v); }

template <class P>
constexpr bool kIsNumber = std::is_same_v<P, double*> || std::is_same_v<P, std::int64_t*> || std::is_same_v<P, int*> ||
                           std::is_same_v<P, std::uint32_t*> || std::is_same_v<P, std::uint16_t*> ||
                           std::is_same_v<P, std::size_t*>;

const char* type_name(const ValueRef& v) {
  return std::visit(
      [](const auto& p) -> const char* {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, double*>) return "number";
        else if constexpr (kIsNumber<P>) return "integer";
        else if constexpr (std::is_same_v<P, bool*>) return "bool";
        else if constexpr (std::is_same_v<P, std::string*> || std::is_same_v<P, TextRef>) return "text";
        else if constexpr (std::is_same_v<P, EnumRef>) return "name";
        else if constexpr (std::is_same_v<P, NumbersRef>) return "numbers";
        else if constexpr (std::is_same_v<P, PathRef>) return "path";
        else return "texts";
      },
      v);
}

template <class T>
bool parse_integer(std::string_view text, T& out) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && end == text.data() + text.size() && !text.empty();
}

bool parse_real(std::string_view text, double& out) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && end == text.data() + text.size() && !text.empty() && std::isfinite(out);
}

double as_number(const ValueRef& v) {
  return std::visit(
      [](const auto& p) -> double {
        using P = std::decay_t<decltype(p)>;
        if constexpr (kIsNumber<P>) return static_cast<double>(*p);
        else return 0.0;
      },
      v);
}

bool is_number(const ValueRef& v) {
  return std::visit([](const auto& p) { return kIsNumber<std::decay_t<decltype(p)>>; }, v);
}

// The texts whose lengths the spec bounds: a text, or each text of a list.
std::vector<std::string_view> bounded_texts(const ValueRef& v) {
  if (const auto* p = std::get_if<std::string*>(&v)) return {**p};
  if (const auto* l = std::get_if<StringsRef>(&v)) return std::vector<std::string_view>(l->list->begin(), l->list->end());
  return {};
}

bool has_length_bounds(const Field& f) {
  return (std::holds_alternative<std::string*>(f.value) || std::holds_alternative<StringsRef>(f.value)) &&
         (std::isfinite(f.spec.min) || std::isfinite(f.spec.max));
}

std::string range_of(const Field& f) {
  const bool lo = std::isfinite(f.spec.min), hi = std::isfinite(f.spec.max);
  if (const auto* e = std::get_if<EnumRef>(&f.value)) {
    std::string s;
    for (const std::string& n : e->names) s += (s.empty() ? "" : ", ") + n;
    return s;
  }
  if (std::holds_alternative<bool*>(f.value)) return "true, false";
  if (has_length_bounds(f)) {
    const double lo_len = std::isfinite(f.spec.min) ? f.spec.min : 0.0;
    if (std::isfinite(f.spec.max)) return fmt::format("{}..{} characters", lo_len, f.spec.max);
    return lo_len == 1.0 ? std::string("non-empty") : fmt::format("≥ {} characters", lo_len);
  }
  if (const auto* n = std::get_if<NumbersRef>(&f.value)) return fmt::format("{} numbers", n->count);
  if (!is_number(f.value) || (!lo && !hi)) return "";
  if (lo && hi)
    return fmt::format("{}{}, {}{}", f.spec.above_min ? "(" : "[", f.spec.min, f.spec.max, f.spec.below_max ? ")" : "]");
  if (lo) return fmt::format("{} {}", f.spec.above_min ? ">" : "≥", f.spec.min);
  return fmt::format("{} {}", f.spec.below_max ? "<" : "≤", f.spec.max);
}

bool within(const Field& f) {
  if (has_length_bounds(f)) {
    for (const std::string_view t : bounded_texts(f.value))
      if (static_cast<double>(t.size()) < f.spec.min || static_cast<double>(t.size()) > f.spec.max) return false;
    return true;
  }
  if (!is_number(f.value)) return true;
  const double v = as_number(f.value);
  if (!std::isfinite(v)) return false;
  if (f.spec.above_min ? !(v > f.spec.min) : !(v >= f.spec.min)) return false;
  return f.spec.below_max ? v < f.spec.max : v <= f.spec.max;
}

std::string outside_message(const Field& f) { return fmt::format("{} = {} is outside {}", f.key, value_text(f), range_of(f)); }

void check_field(const Field& f, const std::string& source, const std::string& where) {
  if (!within(f)) throw core::InputError(source, where + outside_message(f));
}

// Sets the field from its text form; false when `text` is not a value of its type.
bool set_value(const Field& f, std::string_view text) {
  return std::visit(
      [&](const auto& p) -> bool {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, EnumRef>) {
          return p.set(text);
        } else if constexpr (std::is_same_v<P, NumbersRef>) {
          std::vector<double> numbers;
          std::istringstream in{std::string(text)};
          for (std::string token; in >> token;) {
            double v = 0.0;
            if (!parse_real(token, v)) return false;
            numbers.push_back(v);
          }
          if (numbers.size() != p.count) return false;
          p.set(numbers);
          return true;
        } else if constexpr (std::is_same_v<P, std::string*>) {
          *p = std::string(text);
          return true;
        } else if constexpr (std::is_same_v<P, TextRef>) {
          return p.set(text).empty();
        } else if constexpr (std::is_same_v<P, PathRef>) {
          if (text.empty()) {
            if (!p.optional) return false;
            p.optional->reset();
          } else if (p.path) {
            *p.path = std::filesystem::path(text);
          } else {
            *p.optional = std::filesystem::path(text);
          }
          return true;
        } else if constexpr (std::is_same_v<P, StringsRef>) {
          p.list->clear();
          std::size_t begin = 0;
          while (begin <= text.size() && !text.empty()) {
            const std::size_t comma = std::min(text.find(',', begin), text.size());
            p.list->emplace_back(core::trim(text.substr(begin, comma - begin), kBlanks));
            begin = comma + 1;
          }
          return true;
        } else if constexpr (std::is_same_v<P, bool*>) {
          if (text == "true" || text == "1") *p = true;
          else if (text == "false" || text == "0") *p = false;
          else return false;
          return true;
        } else if constexpr (std::is_same_v<P, double*>) {
          return parse_real(text, *p);
        } else {
          return parse_integer(text, *p);
        }
      },
      f.value);
}

} // namespace

const Field* Fields::find(std::string_view key) const {
  for (const Field& f : fields_)
    if (f.key == key) return &f;
  return nullptr;
}

std::string closest_key(const Fields& fields, std::string_view key) {
  const Field* best = nullptr;
  std::size_t best_distance = 0;
  for (const Field& f : fields.list()) {
    const std::size_t d = core::edit_distance(key, f.key);
    if (!best || d < best_distance) {
      best = &f;
      best_distance = d;
    }
  }
  if (best && best_distance <= std::max<std::size_t>(2, key.size() / 3)) return best->key;
  return "";
}

std::string unknown_key_message(const Fields& fields, std::string_view key) {
  const std::string closest = closest_key(fields, key);
  if (!closest.empty()) return fmt::format("unknown option '{}' (did you mean '{}'?)", key, closest);
  return fmt::format("unknown option '{}'", key);
}

std::string range_text(const Field& field) { return range_of(field); }
bool in_range(const Field& field) { return within(field); }

void check_range(const Field& field, const std::string& source) { check_field(field, source, ""); }

std::string range_problem(const Fields& fields) {
  for (const Field& f : fields.list())
    if (!within(f)) return outside_message(f);
  return "";
}

std::string value_text(const Field& field) {
  return std::visit(
      [](const auto& p) -> std::string {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, EnumRef> || std::is_same_v<P, TextRef>) {
          return p.get();
        } else if constexpr (std::is_same_v<P, NumbersRef>) {
          std::string out;
          for (const double v : p.get()) out += (out.empty() ? "" : " ") + format_number(v);
          return out;
        } else if constexpr (std::is_same_v<P, PathRef>) {
          if (p.path) return p.path->string();
          return *p.optional ? (*p.optional)->string() : std::string();
        } else if constexpr (std::is_same_v<P, StringsRef>) {
          std::string out;
          for (const std::string& t : *p.list) out += (out.empty() ? "" : ",") + t;
          return out;
        } else if constexpr (std::is_same_v<P, std::string*>) {
          return *p;
        } else if constexpr (std::is_same_v<P, bool*>) {
          return *p ? "true" : "false";
        } else if constexpr (std::is_same_v<P, double*>) {
          return format_number(*p);
        } else {
          return std::to_string(*p);
        }
      },
      field.value);
}

std::string to_text(const Fields& fields) {
  std::string out;
  for (const Field& f : fields.list()) out += f.key + "=" + value_text(f) + "\n";
  return out;
}

void parse_text(Fields& fields, const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  std::set<std::string> seen;
  for (int number = 1; std::getline(in, line); ++number) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    const std::string_view body = core::trim(line, kBlanks);
    if (body.empty()) continue;
    const std::string where = fmt::format("line {}: ", number);
    const auto eq = body.find('=');
    if (eq == std::string_view::npos) throw core::InputError(source, where + "expected key=value");
    const std::string key(core::trim(body.substr(0, eq), kBlanks));
    const std::string_view value = core::trim(body.substr(eq + 1), kBlanks);
    const Field* f = fields.find(key);
    if (!f) throw core::InputError(source, where + unknown_key_message(fields, key));
    if (!seen.insert(key).second) throw core::InputError(source, where + "'" + key + "' is given twice");
    if (!set_value(*f, value))
      throw core::InputError(source, fmt::format("{}bad value '{}' for {} (a {}{}{})", where, value, key, type_name(f->value),
                                                 range_of(*f).empty() ? "" : ": ", range_of(*f)));
    check_field(*f, source, where);
  }
}

void check_ranges(const Fields& fields, const std::string& source) {
  for (const Field& f : fields.list()) check_field(f, source, "");
}

std::string markdown_table(const Fields& fields) {
  std::string out = "| key | type | unit | range | default | meaning |\n|---|---|---|---|---|---|\n";
  for (const Field& f : fields.list()) {
    std::string value = value_text(f);
    if (std::holds_alternative<double*>(f.value)) value = fmt::format("{}", as_number(f.value));  // shortest exact form
    const auto* path = std::get_if<PathRef>(&f.value);
    const std::string shown = path && path->optional && !*path->optional ? "absent" : value.empty() ? "" : "`" + value + "`";
    out += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", f.key, type_name(f.value), f.spec.unit, range_of(f), shown,
                       f.spec.doc);
  }
  return out;
}

} // namespace ave::base::options
