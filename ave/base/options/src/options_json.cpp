#include "ave/base/options/options_json.hpp"

#include "ave/base/core/edit_distance.hpp"
#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

namespace ave::base::options {

namespace {

using nlohmann::json;

json value_json(const Field& f) {
  return std::visit(
      [](const auto& p) -> json {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, EnumRef>) {
          const std::string name = p.get();
          return p.reset && name.empty() ? json(nullptr) : json(name);
        } else if constexpr (std::is_same_v<P, NumbersRef> || std::is_same_v<P, TextRef> || std::is_same_v<P, TextsRef>) {
          return p.get();
        } else if constexpr (std::is_same_v<P, PathRef>) {
          if (p.path) return p.path->string();
          return *p.optional ? json((*p.optional)->string()) : json(nullptr);
        } else if constexpr (std::is_same_v<P, ListRef>) {
          json list = json::array();
          for (std::size_t i = 0; i < p.size(); ++i) {
            Fields element;
            p.element(i, element);
            list.push_back(to_json(element));
          }
          return list;
        } else if constexpr (std::is_same_v<P, ChoiceRef>) {
          for (const Alternative& a : p.alternatives)
            if (a.held()) {
              Fields form;
              a.visit(form);
              return to_json(form);
            }
          return nullptr;
        } else {
          return *p;
        }
      },
      f.value);
}

// Where a key sits in the object tree: "a.b.c" -> {"a", "b", "c"}.
std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  for (std::size_t dot; (dot = key.find('.', begin)) != std::string::npos; begin = dot + 1)
    parts.push_back(key.substr(begin, dot - begin));
  parts.push_back(key.substr(begin));
  return parts;
}

struct Reading {
  const std::string& source;
  const std::filesystem::path& base_dir;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw core::InputError(source, where.empty() ? what : where + ": " + what);
  }
};

// False when `v` is a whole number outside T's range.
template <class T>
bool set_integer(T& out, const json& v, const std::string& where, const Reading& r) {
  if (!v.is_number()) r.fail(where, fmt::format("expected an integer, got {}", json_type(v)));
  // Strict types: a JSON number written with a fraction or exponent is not an integer, even 1.0e6.
  if (v.is_number_float()) r.fail(where, fmt::format("expected an integer, got {}", v.dump()));
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<T>::max())) return false;
    out = static_cast<T>(u);
  } else {
    const auto i = v.get<std::int64_t>();
    if (i < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
        (i > 0 && static_cast<std::uint64_t>(i) > static_cast<std::uint64_t>(std::numeric_limits<T>::max())))
      return false;
    out = static_cast<T>(i);
  }
  return true;
}

std::string text_of(const json& v, const std::string& where, const Reading& r) {
  if (!v.is_string()) r.fail(where, fmt::format("expected a string, got {}", json_type(v)));
  const auto& s = v.get_ref<const std::string&>();
  if (s.find('\0') != std::string::npos) r.fail(where, "contains a NUL character");
  return s;
}

std::filesystem::path path_of(const json& v, const std::string& where, const Reading& r) {
  const std::string s = text_of(v, where, r);
  if (s.empty()) r.fail(where, "must not be empty");
  std::filesystem::path p(s);
  if (p.is_relative() && !r.base_dir.empty()) p = r.base_dir / p;
  return p.lexically_normal();
}

void read_object(Fields& fields, const json& j, const std::string& prefix, const std::string& path,
                 const std::vector<std::string>& elsewhere, const Reading& r);

void read_numbers(const NumbersRef& p, const Spec& spec, const json& v, const std::string& where, const Reading& r) {
  if (!v.is_array()) r.fail(where, fmt::format("expected {} numbers, got {}", p.count, json_type(v)));
  if (v.size() != p.count) r.fail(where, fmt::format("expected {} numbers, got {}", p.count, v.size()));
  std::vector<double> numbers;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string at = fmt::format("{}[{}]", where, i);
    if (!v[i].is_number()) r.fail(at, fmt::format("expected a number, got {}", json_type(v[i])));
    const double x = v[i].get<double>();
    Spec each = spec;
    double scratch = x;
    const Field one{"", &scratch, each};
    if (!in_range(one)) {
      const std::string range = interval_text(spec);
      r.fail(at, fmt::format("{} is out of range{}{}", v[i].dump(), range.empty() ? "" : " " + range,
                             spec.unit.empty() ? "" : " " + std::string(spec.unit)));
    }
    numbers.push_back(x);
  }
  p.set(numbers);
}

void read_list(const ListRef& p, const Spec& spec, const json& v, const std::string& where, const Reading& r) {
  if (!v.is_array()) r.fail(where, fmt::format("expected an array, got {}", json_type(v)));
  if (static_cast<double>(v.size()) > spec.max)
    r.fail(where, fmt::format("{} entries; at most {} are allowed", v.size(), spec.max));
  p.clear();
  for (std::size_t i = 0; i < v.size(); ++i) {
    Fields element;
    p.append(element);
    read_object(element, v[i], "", fmt::format("{}[{}]", where, i), {}, r);
  }
}

// A choice's form is the one whose top-level keys `v` uses; a lone form is always the one.
void read_choice(const ChoiceRef& p, const json& v, const std::string& where, const Reading& r) {
  if (v.is_null() && p.clear) {
    p.clear();
    return;
  }
  if (!v.is_object()) r.fail(where, fmt::format("expected an object, got {}", json_type(v)));
  std::vector<const Alternative*> meant;
  std::vector<std::string> all_keys;
  for (const Alternative& a : p.alternatives) {
    const std::vector<std::string> keys = form_keys(a);
    all_keys.insert(all_keys.end(), keys.begin(), keys.end());
    const bool uses = std::any_of(keys.begin(), keys.end(), [&](const std::string& k) { return v.contains(k); });
    if (uses || p.alternatives.size() == 1) meant.push_back(&a);
  }
  if (meant.size() != 1) {
    // A misspelt key is reported as such rather than as a missing form.
    for (const auto& [name, value] : v.items()) {
      if (std::find(all_keys.begin(), all_keys.end(), name) != all_keys.end()) continue;
      std::string closest;
      std::size_t best = 3;
      for (const std::string& k : all_keys)
        if (const std::size_t d = core::edit_distance(name, k); d < best) {
          best = d;
          closest = k;
        }
      r.fail(where + "." + name, fmt::format("unknown key{}", closest.empty() ? "" : fmt::format(" (did you mean '{}'?)", closest)));
    }
    r.fail(where, fmt::format("give exactly one of {}", forms_text(p)));
  }
  Fields form;
  if (meant.front()->held()) meant.front()->visit(form);
  else meant.front()->choose(form);
  read_object(form, v, "", where, {}, r);
}

void set_from_json(const Field& f, const json& v, const std::string& where, const Reading& r) {
  bool representable = true;
  std::visit(
      [&](const auto& p) {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, EnumRef>) {
          if (v.is_null() && p.reset) {
            p.reset();
            return;
          }
          const std::string s = text_of(v, where, r);
          if (!p.set(s)) {
            std::string names;
            for (const std::string& n : p.names) names += (names.empty() ? "" : "|") + n;
            r.fail(where, fmt::format("'{}' is not one of {}", s, names));
          }
        } else if constexpr (std::is_same_v<P, TextRef>) {
          if (const std::string why = p.set(text_of(v, where, r)); !why.empty()) r.fail(where, why);
        } else if constexpr (std::is_same_v<P, PathRef>) {
          if (v.is_null() && p.optional) p.optional->reset();
          else if (p.path) *p.path = path_of(v, where, r);
          else *p.optional = path_of(v, where, r);
        } else if constexpr (std::is_same_v<P, TextsRef>) {
          if (!v.is_array()) r.fail(where, fmt::format("expected an array, got {}", json_type(v)));
          p.clear();
          for (std::size_t i = 0; i < v.size(); ++i) {
            const std::string at = fmt::format("{}[{}]", where, i);
            if (const std::string why = p.add(text_of(v[i], at, r)); !why.empty()) r.fail(at, why);
          }
        } else if constexpr (std::is_same_v<P, NumbersRef>) {
          read_numbers(p, f.spec, v, where, r);
        } else if constexpr (std::is_same_v<P, ListRef>) {
          read_list(p, f.spec, v, where, r);
        } else if constexpr (std::is_same_v<P, ChoiceRef>) {
          read_choice(p, v, where, r);
        } else if constexpr (std::is_same_v<P, std::string*>) {
          *p = text_of(v, where, r);
        } else if constexpr (std::is_same_v<P, bool*>) {
          if (!v.is_boolean()) r.fail(where, fmt::format("expected true or false, got {}", json_type(v)));
          *p = v.get<bool>();
        } else if constexpr (std::is_same_v<P, double*>) {
          if (!v.is_number()) r.fail(where, fmt::format("expected a number, got {}", json_type(v)));
          *p = v.get<double>();
        } else {
          representable = set_integer(*p, v, where, r);
        }
      },
      f.value);
  if (representable && in_range(f)) return;
  const bool text = std::holds_alternative<std::string*>(f.value) || std::holds_alternative<TextsRef>(f.value);
  if (text && f.spec.min >= 1 && std::holds_alternative<std::string*>(f.value) && std::get<std::string*>(f.value)->empty())
    r.fail(where, "must not be empty");
  if (text) r.fail(where, fmt::format("must be {}", range_text(f)));
  const std::string range = range_text(f);
  r.fail(where, fmt::format("{} is out of range{}{}", v.dump(), range.empty() ? "" : " " + range,
                            f.spec.unit.empty() ? "" : " " + std::string(f.spec.unit)));
}

std::string joined(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

void read_object(Fields& fields, const json& j, const std::string& prefix, const std::string& path,
                 const std::vector<std::string>& elsewhere, const Reading& r) {
  if (!j.is_object()) r.fail(path, fmt::format("expected an object, got {}", json_type(j)));
  for (const auto& [name, value] : j.items()) {
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    if (prefix.empty() && std::find(elsewhere.begin(), elsewhere.end(), name) != elsewhere.end()) continue;
    if (const Field* f = fields.find(key)) {
      set_from_json(*f, value, joined(path, name), r);
      continue;
    }
    bool is_prefix = false;
    for (const Field& f : fields.list())
      if (f.key.rfind(key + ".", 0) == 0) is_prefix = true;
    if (is_prefix) {
      read_object(fields, value, key, joined(path, name), elsewhere, r);
      continue;
    }
    std::string closest = closest_key(fields, key);
    if (!prefix.empty() && closest.rfind(prefix + ".", 0) == 0) closest = closest.substr(prefix.size() + 1);
    if (closest.find('.') != std::string::npos) closest.clear();  // not a key of this object
    r.fail(joined(path, name), fmt::format("unknown key{}", closest.empty() ? "" : fmt::format(" (did you mean '{}'?)", closest)));
  }
  // The required members of this object (not of objects nested in it: those are checked there).
  for (const Field& f : fields.list()) {
    if (!f.spec.required) continue;
    const std::string name = prefix.empty() ? f.key : f.key.rfind(prefix + ".", 0) == 0 ? f.key.substr(prefix.size() + 1) : "";
    if (name.empty() || name.find('.') != std::string::npos || j.contains(name)) continue;
    const auto* e = std::get_if<EnumRef>(&f.value);
    std::string names;
    if (e)
      for (const std::string& n : e->names) names += (names.empty() ? "" : "|") + n;
    r.fail(joined(path, name), names.empty() ? "is required" : fmt::format("is required ({})", names));
  }
}

} // namespace

std::string json_type(const json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  return "an object";
}

json to_json(const Fields& fields) {
  json out = json::object();
  for (const Field& f : fields.list()) {
    json* node = &out;
    const std::vector<std::string> parts = split_key(f.key);
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) node = &(*node)[parts[i]];
    (*node)[parts.back()] = value_json(f);
  }
  return out;
}

void from_json(Fields& fields, const json& j, const std::string& source, const std::string& path,
               const JsonReading& reading) {
  read_object(fields, j, "", path, reading.elsewhere, Reading{source, reading.base_dir});
}

} // namespace ave::base::options
