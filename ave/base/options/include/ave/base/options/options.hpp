#pragma once
// AVE's one options idiom. An options struct lists its members once, in a member function
//
//   void visit(ave::base::options::Fields& f) {
//     f.add("window_ns", window_ns, {.unit = "ns", .min = 1, .doc = "sliding window of device time"});
//     f.add_enum("mode", mode, {{Mode::a, "a"}, {Mode::b, "b"}}, {.doc = "..."});
//     f.nest("clock", clock);  // another visitable struct; its keys become "clock.<key>"
//   }
//
// and that one list drives the "key=value" text (to_text / from_text, this header), JSON
// (options_json.hpp), `--print-config` and the option tables of docs/ (markdown_table). Every key
// is the member's name, units in the name as everywhere in AVE (CONVENTIONS.md).
//
// Thread safety: a Fields holds pointers into the struct it visited; use it on one thread, while
// that struct lives. Nothing here has state of its own.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace ave::base::options {

// What a visit says of one option besides its key and member.
struct Spec {
  std::string_view unit;                                      // "" for a dimensionless value
  // Range of a number: [min, max]; of a text or each text of a list: its length in characters.
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  std::string_view doc;                                       // one line: what it does
  bool above_min = false;                                     // true: min itself is excluded
  bool below_max = false;                                     // true: max itself is excluded
};

// An enum member, reached through its names (the text and JSON forms are the names).
struct EnumRef {
  std::function<std::string()> get;
  std::function<bool(std::string_view)> set;  // false: not one of `names`
  std::vector<std::string> names;
};

// A fixed number of doubles (a matrix row-major, a vector), reached through a getter and setter.
// Text: the numbers separated by spaces; JSON: an array.
struct NumbersRef {
  std::function<std::vector<double>()> get;
  std::function<void(const std::vector<double>&)> set;  // given exactly `count` finite numbers
  std::size_t count = 0;
};

// A path. In JSON, a relative path is resolved against the reading's base folder (the
// configuration file's); an optional one may be null (absent). Never empty.
struct PathRef {
  std::filesystem::path* path = nullptr;                   // exactly one of the two is set
  std::optional<std::filesystem::path>* optional = nullptr;
};

// A value with a text form of its own (an octal mode, say), reached through a getter and a setter
// that says why a text is not a value ("" when it is). JSON: a string.
struct TextRef {
  std::function<std::string()> get;
  std::function<std::string(std::string_view)> set;
};

// A list of texts. Text form: the texts separated by commas; JSON: an array of strings.
struct StringsRef {
  std::vector<std::string>* list = nullptr;
};

using ValueRef = std::variant<double*, std::int64_t*, int*, std::uint32_t*, std::uint16_t*, std::size_t*, bool*,
                              std::string*, EnumRef, NumbersRef, PathRef, TextRef, StringsRef>;

struct Field {
  std::string key;  // "name", or "prefix.name" for a nested struct's member
  ValueRef value;
  Spec spec;
};

// The members one visit listed, in its order.
class Fields {
public:
  Fields& add(std::string_view key, double& v, Spec spec = {}) { return push(key, &v, spec); }
  Fields& add(std::string_view key, std::int64_t& v, Spec spec = {}) { return push(key, &v, spec); }
  Fields& add(std::string_view key, int& v, Spec spec = {}) { return push(key, &v, spec); }
  Fields& add(std::string_view key, std::uint32_t& v, Spec spec = {}) { return push(key, &v, spec); }
  Fields& add(std::string_view key, std::uint16_t& v, Spec spec = {}) { return push(key, &v, spec); }
  Fields& add(std::string_view key, std::size_t& v, Spec spec = {}) { return push(key, &v, spec); }
  Fields& add(std::string_view key, std::filesystem::path& v, Spec spec = {}) { return push(key, PathRef{&v, nullptr}, spec); }
  Fields& add(std::string_view key, std::optional<std::filesystem::path>& v, Spec spec = {}) {
    return push(key, PathRef{nullptr, &v}, spec);
  }
  Fields& add(std::string_view key, std::vector<std::string>& v, Spec spec = {}) { return push(key, StringsRef{&v}, spec); }
  Fields& add_text(std::string_view key, std::function<std::string()> get, std::function<std::string(std::string_view)> set,
                   Spec spec = {}) {
    return push(key, TextRef{std::move(get), std::move(set)}, spec);
  }
  Fields& add(std::string_view key, bool& v, Spec spec = {}) { return push(key, &v, spec); }
  Fields& add(std::string_view key, std::string& v, Spec spec = {}) { return push(key, &v, spec); }

  template <class E>
  Fields& add_enum(std::string_view key, E& v, std::initializer_list<std::pair<E, std::string_view>> names,
                   Spec spec = {}) {
    return add_enum_of(key, v, names, spec);
  }
  // The same with the names in any range of (E, name) pairs (a table the module keeps anyway).
  template <class E, class Names>
  Fields& add_enum_of(std::string_view key, E& v, const Names& names, Spec spec = {}) {
    std::vector<std::pair<E, std::string>> table;
    EnumRef ref;
    for (const auto& [value, name] : names) {
      table.emplace_back(value, std::string(name));
      ref.names.emplace_back(name);
    }
    ref.get = [&v, table] {
      for (const auto& entry : table)
        if (entry.first == v) return entry.second;
      return std::string("?");
    };
    ref.set = [&v, table](std::string_view name) {
      for (const auto& entry : table)
        if (entry.second == name) {
          v = entry.first;
          return true;
        }
      return false;
    };
    return push(key, std::move(ref), spec);
  }

  Fields& add_numbers(std::string_view key, std::size_t count, std::function<std::vector<double>()> get,
                      std::function<void(const std::vector<double>&)> set, Spec spec = {}) {
    return push(key, NumbersRef{std::move(get), std::move(set), count}, spec);
  }

  // A member that is itself visitable: its keys are listed as "<prefix>.<key>".
  template <class Options>
  Fields& nest(std::string_view prefix, Options& sub) {
    Fields inner;
    sub.visit(inner);
    for (Field& f : inner.fields_) {
      f.key = std::string(prefix) + "." + f.key;
      fields_.push_back(std::move(f));
    }
    return *this;
  }

  const std::vector<Field>& list() const { return fields_; }
  std::vector<Field>& list() { return fields_; }
  // The field with this key, or null.
  const Field* find(std::string_view key) const;

private:
  Fields& push(std::string_view key, ValueRef value, const Spec& spec) {
    fields_.push_back(Field{std::string(key), std::move(value), spec});
    return *this;
  }
  std::vector<Field> fields_;
};

// One "key=value" line per field, in visit order; doubles with 17 significant digits so that
// parsing the text gives back the same bits; booleans true/false; enums by name.
std::string to_text(const Fields& fields);

// Sets fields from "key=value" lines (blanks around key and value ignored, '#' starts a comment,
// a key may come once). Keys not given keep their value. Throws ave::base::core::InputError
// naming `source` and the line for a line without '=', an unknown key (with the closest known
// one), a repeated key, a value that is not a complete, finite value of the field's type, or one
// outside its range.
void parse_text(Fields& fields, const std::string& text, const std::string& source);

// Throws ave::base::core::InputError naming `source` and the key for a number outside its range
// or not finite.
void check_ranges(const Fields& fields, const std::string& source);

// The same for one field.
void check_range(const Field& field, const std::string& source);

// "key = value is outside [min, max]" for the first field out of its range, "" when none is.
std::string range_problem(const Fields& fields);

// "unknown option 'k'", with " (did you mean 'key'?)" when a known key is close to it.
std::string unknown_key_message(const Fields& fields, std::string_view key);
// The known key closest to `key` when one is close (a few edits), else "".
std::string closest_key(const Fields& fields, std::string_view key);
// The field's range as the messages and docs write it ("[1, 10]", "> 0", "red, green"; "" for none),
// and whether its value lies in it (always for a non-number).
std::string range_text(const Field& field);
bool in_range(const Field& field);

// The value as to_text writes it (without the key).
std::string value_text(const Field& field);

// A Markdown table of the fields: key, type, unit, range, default (the values the struct holds
// now) and meaning. docs/ embeds these tables; a test keeps them equal to this output.
std::string markdown_table(const Fields& fields);

// `use(fields)` on the fields of a copy of `o` (a visit needs a mutable struct).
template <class Options, class Use>
auto with_fields(const Options& o, Use&& use) {
  Options copy = o;
  Fields f;
  copy.visit(f);
  return use(f);
}

// The same for a struct: its values printed, parsed, range-checked, tabulated.
template <class Options>
std::string to_text(const Options& o) {
  return with_fields(o, [](const Fields& f) { return to_text(f); });
}

template <class Options>
Options from_text(const std::string& text, const std::string& source) {
  Options o;
  Fields f;
  o.visit(f);
  parse_text(f, text, source);
  return o;
}

template <class Options>
std::string range_problem(const Options& o) {
  return with_fields(o, [](const Fields& f) { return range_problem(f); });
}

template <class Options>
std::string markdown_table(const Options& o) {
  return with_fields(o, [](const Fields& f) { return markdown_table(f); });
}

} // namespace ave::base::options
