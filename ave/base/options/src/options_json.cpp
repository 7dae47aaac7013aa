#include "ave/base/options/options_json.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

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
        if constexpr (std::is_same_v<P, EnumRef> || std::is_same_v<P, NumbersRef>) return p.get();
        else return *p;
      },
      f.value);
}

// Where a key sits in the object tree: "a.b.c" -> {"a", "b"} and "c".
std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  for (std::size_t dot; (dot = key.find('.', begin)) != std::string::npos; begin = dot + 1)
    parts.push_back(key.substr(begin, dot - begin));
  parts.push_back(key.substr(begin));
  return parts;
}

template <class T>
void set_integer(T& out, const json& v, const std::string& where, const std::string& source) {
  auto fail = [&](const std::string& what) { throw core::InputError(source, where + ": " + what); };
  if (!v.is_number()) fail(fmt::format("expected an integer, got {}", v.type_name()));
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!std::isfinite(d) || std::floor(d) != d) fail(fmt::format("expected an integer, got {}", v.dump()));
    if (d < static_cast<double>(std::numeric_limits<T>::min()) || d > static_cast<double>(std::numeric_limits<T>::max()))
      fail(fmt::format("{} is out of range", v.dump()));
    out = static_cast<T>(d);
  } else if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<T>::max())) fail(fmt::format("{} is out of range", v.dump()));
    out = static_cast<T>(u);
  } else {
    const auto i = v.get<std::int64_t>();
    if (i < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
        (i > 0 && static_cast<std::uint64_t>(i) > static_cast<std::uint64_t>(std::numeric_limits<T>::max())))
      fail(fmt::format("{} is out of range", v.dump()));
    out = static_cast<T>(i);
  }
}

void set_from_json(const Field& f, const json& v, const std::string& where, const std::string& source) {
  auto fail = [&](const std::string& what) { throw core::InputError(source, where + ": " + what); };
  std::visit(
      [&](const auto& p) {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, EnumRef>) {
          if (!v.is_string() || !p.set(v.get<std::string>())) fail(fmt::format("expected one of {}, got {}", range_text(f), v.dump()));
        } else if constexpr (std::is_same_v<P, NumbersRef>) {
          std::vector<double> numbers;
          if (v.is_array())
            for (const json& x : v)
              if (x.is_number() && std::isfinite(x.get<double>())) numbers.push_back(x.get<double>());
          if (!v.is_array() || numbers.size() != v.size() || numbers.size() != p.count)
            fail(fmt::format("expected an array of {} numbers, got {}", p.count, v.dump()));
          p.set(numbers);
        } else if constexpr (std::is_same_v<P, std::string*>) {
          if (!v.is_string()) fail(fmt::format("expected a string, got {}", v.type_name()));
          *p = v.get<std::string>();
        } else if constexpr (std::is_same_v<P, bool*>) {
          if (!v.is_boolean()) fail(fmt::format("expected true or false, got {}", v.dump()));
          *p = v.get<bool>();
        } else if constexpr (std::is_same_v<P, double*>) {
          if (!v.is_number()) fail(fmt::format("expected a number, got {}", v.type_name()));
          *p = v.get<double>();
        } else {
          set_integer(*p, v, where, source);
        }
      },
      f.value);
  if (!in_range(f)) fail(fmt::format("{} is outside {}", v.dump(), range_text(f)));
}

std::string joined(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

void read_object(Fields& fields, const json& j, const std::string& prefix, const std::string& path,
                 const std::string& source) {
  if (!j.is_object())
    throw core::InputError(source, fmt::format("{}: expected an object, got {}", path.empty() ? "options" : path, j.type_name()));
  for (const auto& [name, value] : j.items()) {
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    if (const Field* f = fields.find(key)) {
      set_from_json(*f, value, joined(path, name), source);
      continue;
    }
    bool is_prefix = false;
    for (const Field& f : fields.list())
      if (f.key.rfind(key + ".", 0) == 0) is_prefix = true;
    if (is_prefix) {
      read_object(fields, value, key, joined(path, name), source);
      continue;
    }
    std::string closest = closest_key(fields, key);
    if (!prefix.empty() && closest.rfind(prefix + ".", 0) == 0) closest = closest.substr(prefix.size() + 1);
    throw core::InputError(source, fmt::format("{}: unknown key{}", joined(path, name),
                                               closest.empty() ? "" : fmt::format(" (did you mean '{}'?)", closest)));
  }
}

} // namespace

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

void from_json(Fields& fields, const json& j, const std::string& source, const std::string& path) {
  read_object(fields, j, "", path, source);
}

} // namespace ave::base::options
