#include "ave/base/options/options.hpp"

#include "ave/base/core/edit_distance.hpp"
#include "ave/base/core/error.hpp"
#include "ave/base/core/text.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <deque>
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
        else if constexpr (std::is_same_v<P, ListRef>) return "list";
        else if constexpr (std::is_same_v<P, ChoiceRef>) return p.alternatives.size() == 1 ? "object" : "one of";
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
std::vector<std::string> bounded_texts(const ValueRef& v) {
  if (const auto* p = std::get_if<std::string*>(&v)) return {**p};
  if (const auto* l = std::get_if<TextsRef>(&v)) return l->get();
  return {};
}

bool has_length_bounds(const Field& f) {
  return (std::holds_alternative<std::string*>(f.value) || std::holds_alternative<TextsRef>(f.value)) &&
         (std::isfinite(f.spec.min) || std::isfinite(f.spec.max));
}

bool in_interval(double v, const Spec& spec) {
  if (!std::isfinite(v)) return false;
  if (spec.above_min ? !(v > spec.min) : !(v >= spec.min)) return false;
  return spec.below_max ? v < spec.max : v <= spec.max;
}

bool is_composite(const ValueRef& v) { return std::holds_alternative<ListRef>(v) || std::holds_alternative<ChoiceRef>(v); }

// The form a choice holds, or null.
const Alternative* held_form(const ChoiceRef& c) {
  for (const Alternative& a : c.alternatives)
    if (a.held()) return &a;
  return nullptr;
}

// `use(key, field)` for every field that holds a value of its own, reaching into the elements of
// lists and the form a choice holds; keys are the full ones ("devices[0].clock.window_ns").
template <class Use>
void for_each_leaf(const Fields& fields, const std::string& prefix, Use&& use) {
  for (const Field& f : fields.list()) {
    const std::string key = prefix + f.key;
    if (const auto* l = std::get_if<ListRef>(&f.value)) {
      for (std::size_t i = 0; i < l->size(); ++i) {
        Fields element;
        l->element(i, element);
        for_each_leaf(element, fmt::format("{}[{}].", key, i), use);
      }
    } else if (const auto* c = std::get_if<ChoiceRef>(&f.value)) {
      if (const Alternative* a = held_form(*c)) {
        Fields form;
        a->visit(form);
        for_each_leaf(form, key + ".", use);
      }
    } else {
      use(key, f);
    }
  }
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
  if (const auto* n = std::get_if<NumbersRef>(&f.value)) {
    const std::string each = interval_text(f.spec);
    return fmt::format("{} numbers{}", n->count, each.empty() ? "" : " in " + each);
  }
  if (std::holds_alternative<ListRef>(f.value)) return hi ? fmt::format("≤ {} entries", f.spec.max) : "";
  if (const auto* c = std::get_if<ChoiceRef>(&f.value)) return c->alternatives.size() == 1 ? "" : forms_text(*c);
  if (!is_number(f.value) || (!lo && !hi)) return "";
  return interval_text(f.spec);
}

bool within(const Field& f) {
  if (has_length_bounds(f)) {
    for (const std::string& t : bounded_texts(f.value))
      if (static_cast<double>(t.size()) < f.spec.min || static_cast<double>(t.size()) > f.spec.max) return false;
    return true;
  }
  if (const auto* n = std::get_if<NumbersRef>(&f.value)) {
    const std::vector<double> numbers = n->get();
    return std::all_of(numbers.begin(), numbers.end(), [&](double v) { return in_interval(v, f.spec); });
  }
  if (const auto* l = std::get_if<ListRef>(&f.value)) return static_cast<double>(l->size()) <= f.spec.max;
  if (!is_number(f.value)) return true;
  return in_interval(as_number(f.value), f.spec);
}

std::string outside_message(const std::string& key, const Field& f) {
  return fmt::format("{} = {} is outside {}", key, value_text(f), range_of(f));
}

void check_field(const Field& f, const std::string& source, const std::string& where) {
  if (!within(f)) throw core::InputError(source, where + outside_message(f.key, f));
}

// The first field out of its range, with its full key, reaching into lists and choices.
std::string first_outside(const Fields& fields, const std::string& prefix) {
  for (const Field& f : fields.list()) {
    if (!within(f)) return outside_message(prefix + f.key, f);
    const std::string key = prefix + f.key;
    if (const auto* l = std::get_if<ListRef>(&f.value)) {
      for (std::size_t i = 0; i < l->size(); ++i) {
        Fields element;
        l->element(i, element);
        if (std::string why = first_outside(element, fmt::format("{}[{}].", key, i)); !why.empty()) return why;
      }
    } else if (const auto* c = std::get_if<ChoiceRef>(&f.value)) {
      if (const Alternative* a = held_form(*c)) {
        Fields form;
        a->visit(form);
        if (std::string why = first_outside(form, key + "."); !why.empty()) return why;
      }
    }
  }
  return "";
}

// Sets the field from its text form; false when `text` is not a value of its type.
bool set_value(const Field& f, std::string_view text) {
  return std::visit(
      [&](const auto& p) -> bool {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, EnumRef>) {
          if (text.empty() && p.reset) {
            p.reset();
            return true;
          }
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
        } else if constexpr (std::is_same_v<P, TextsRef>) {
          p.clear();
          std::size_t begin = 0;
          while (begin <= text.size() && !text.empty()) {
            const std::size_t comma = std::min(text.find(',', begin), text.size());
            if (!p.add(core::trim(text.substr(begin, comma - begin), kBlanks)).empty()) return false;
            begin = comma + 1;
          }
          return true;
        } else if constexpr (std::is_same_v<P, ListRef> || std::is_same_v<P, ChoiceRef>) {
          return false;  // set through their members' keys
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

std::string interval_text(const Spec& spec) {
  const bool lo = std::isfinite(spec.min), hi = std::isfinite(spec.max);
  if (lo && hi) return fmt::format("{}{}, {}{}", spec.above_min ? "(" : "[", spec.min, spec.max, spec.below_max ? ")" : "]");
  if (lo) return fmt::format("{} {}", spec.above_min ? ">" : "≥", spec.min);
  if (hi) return fmt::format("{} {}", spec.below_max ? "<" : "≤", spec.max);
  return "";
}

std::vector<std::string> form_keys(const Alternative& form) {
  Fields f;
  form.prototype(f);
  std::vector<std::string> keys;
  for (const Field& field : f.list()) {
    std::string top = field.key.substr(0, field.key.find('.'));
    if (std::find(keys.begin(), keys.end(), top) == keys.end()) keys.push_back(std::move(top));
  }
  return keys;
}

std::string forms_text(const ChoiceRef& choice) {
  std::string out;
  for (std::size_t i = 0; i < choice.alternatives.size(); ++i) {
    std::string keys;
    for (const std::string& k : form_keys(choice.alternatives[i])) keys += (keys.empty() ? "" : ", ") + k;
    out += (i == 0 ? "" : i + 1 == choice.alternatives.size() ? " or " : ", ") + ("{" + keys + "}");
  }
  return out;
}

void check_range(const Field& field, const std::string& source) { check_field(field, source, ""); }

std::string range_problem(const Fields& fields) { return first_outside(fields, ""); }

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
        } else if constexpr (std::is_same_v<P, TextsRef>) {
          std::string out;
          for (const std::string& t : p.get()) out += (out.empty() ? "" : ",") + t;
          return out;
        } else if constexpr (std::is_same_v<P, ListRef>) {
          return fmt::format("{} entries", p.size());
        } else if constexpr (std::is_same_v<P, ChoiceRef>) {
          const Alternative* a = held_form(p);
          return a ? a->name : std::string();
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
  for_each_leaf(fields, "", [&](const std::string& key, const Field& f) { out += key + "=" + value_text(f) + "\n"; });
  return out;
}

namespace {

// The field that holds `key`'s value: one of `fields`, or a member of a list element
// ("devices[2].id"; the index may be the list's size, which appends an element) or of a choice's
// form ("world.anchor.lat_deg"; naming another form than the one held makes it held). `visited`
// keeps the Fields of the elements and forms reached. Null, with `why`, when there is none.
const Field* resolve(Fields& fields, std::string_view key, std::deque<Fields>& visited, std::string& why) {
  if (const Field* f = fields.find(key); f && !is_composite(f->value)) return f;
  for (const Field& f : fields.list()) {
    if (key.size() <= f.key.size() || key.substr(0, f.key.size()) != f.key) continue;
    std::string_view rest = key.substr(f.key.size());
    if (const auto* l = std::get_if<ListRef>(&f.value); l && rest.front() == '[') {
      const std::size_t close = rest.find(']');
      std::size_t index = 0;
      if (close == std::string_view::npos || close + 1 >= rest.size() || rest[close + 1] != '.' ||
          !parse_integer(rest.substr(1, close - 1), index)) {
        why = fmt::format("'{}': expected {}[index].member", key, f.key);
        return nullptr;
      }
      Fields& element = visited.emplace_back();
      if (index < l->size()) {
        l->element(index, element);
      } else if (index == l->size() && static_cast<double>(index) < f.spec.max) {
        l->append(element);
      } else {
        why = fmt::format("'{}': {} has {} entries; the next is [{}]", key, f.key, l->size(), l->size());
        return nullptr;
      }
      return resolve(element, rest.substr(close + 2), visited, why);
    }
    if (const auto* c = std::get_if<ChoiceRef>(&f.value); c && rest.front() == '.') {
      rest.remove_prefix(1);
      const std::string top(rest.substr(0, rest.find('.')));
      for (const Alternative& a : c->alternatives) {
        const std::vector<std::string> keys = form_keys(a);
        if (std::find(keys.begin(), keys.end(), top) == keys.end()) continue;
        Fields& form = visited.emplace_back();
        if (a.held()) a.visit(form);
        else a.choose(form);
        return resolve(form, rest, visited, why);
      }
    }
  }
  why = unknown_key_message(fields, key);
  return nullptr;
}

} // namespace

void parse_text(Fields& fields, const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  std::set<std::string> seen;
  std::deque<Fields> visited;
  for (int number = 1; std::getline(in, line); ++number) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    const std::string_view body = core::trim(line, kBlanks);
    if (body.empty()) continue;
    const std::string where = fmt::format("line {}: ", number);
    const auto eq = body.find('=');
    if (eq == std::string_view::npos) throw core::InputError(source, where + "expected key=value");
    const std::string key(core::trim(body.substr(0, eq), kBlanks));
    const std::string_view value = core::trim(body.substr(eq + 1), kBlanks);
    std::string why;
    const Field* f = resolve(fields, key, visited, why);
    if (!f) throw core::InputError(source, where + why);
    if (!seen.insert(key).second) throw core::InputError(source, where + "'" + key + "' is given twice");
    if (!set_value(*f, value))
      throw core::InputError(source, fmt::format("{}bad value '{}' for {} (a {}{}{})", where, value, key, type_name(f->value),
                                                 range_of(*f).empty() ? "" : ": ", range_of(*f)));
    if (!within(*f)) throw core::InputError(source, where + outside_message(key, *f));
  }
}

void check_ranges(const Fields& fields, const std::string& source) {
  if (const std::string why = first_outside(fields, ""); !why.empty()) throw core::InputError(source, why);
}

namespace {

std::string default_shown(const Field& f) {
  if (f.spec.required) return "required";
  if (const auto* path = std::get_if<PathRef>(&f.value); path && path->optional && !*path->optional) return "absent";
  if (const auto* e = std::get_if<EnumRef>(&f.value); e && e->reset && e->get().empty()) return "absent";
  if (const auto* c = std::get_if<ChoiceRef>(&f.value)) return held_form(*c) ? "`" + held_form(*c)->name + "`" : "absent";
  if (const auto* l = std::get_if<ListRef>(&f.value)) return l->size() == 0 ? "`[]`" : fmt::format("{} entries", l->size());
  std::string value = value_text(f);
  if (std::holds_alternative<double*>(f.value)) value = fmt::format("{}", as_number(f.value));  // shortest exact form
  return value.empty() ? "" : "`" + value + "`";
}

// A row per field; a list's element members as "key[i].<member>", a choice's forms' members as
// "key.<member>", from default values of their own.
void table_rows(const Fields& fields, const std::string& prefix, std::string& out) {
  for (const Field& f : fields.list()) {
    const std::string key = prefix + f.key;
    out += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", key, type_name(f.value), f.spec.unit, range_of(f),
                       default_shown(f), f.spec.doc);
    if (const auto* l = std::get_if<ListRef>(&f.value)) {
      Fields element;
      l->prototype(element);
      table_rows(element, key + "[i].", out);
    } else if (const auto* c = std::get_if<ChoiceRef>(&f.value)) {
      for (const Alternative& a : c->alternatives) {
        Fields form;
        a.prototype(form);
        table_rows(form, key + ".", out);
      }
    }
  }
}

} // namespace

std::string markdown_table(const Fields& fields) {
  std::string out = "| key | type | unit | range | default | meaning |\n|---|---|---|---|---|---|\n";
  table_rows(fields, "", out);
  return out;
}

} // namespace ave::base::options
