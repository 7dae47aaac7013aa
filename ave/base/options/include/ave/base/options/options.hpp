#pragma once
// AVE's one options idiom. An options struct lists its members once, in a member function
//
//   void visit(ave::base::options::Fields& f) {
//     f.add("window_ns", window_ns, {.unit = "ns", .min = 1, .doc = "sliding window of device time"});
//     f.add_enum("mode", mode, {{Mode::a, "a"}, {Mode::b, "b"}}, {.doc = "..."});
//     f.nest("clock", clock);  // another visitable struct; its keys become "clock.<key>"
//     f.add_list("devices", devices, {.max = 256});   // a list of visitable structs
//     f.add_optional("intrinsics", intrinsics);       // an optional visitable struct
//     f.add_choice("world", world, {...}, true);      // one of several forms (a std::variant, ...)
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
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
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
  bool required = false;                                      // a JSON object must give it
};

// An enum member, reached through its names (the text and JSON forms are the names).
struct EnumRef {
  std::function<std::string()> get;           // "" when an optional enum is absent
  std::function<bool(std::string_view)> set;  // false: not one of `names`
  std::vector<std::string> names;
  std::function<void()> reset;                // makes an optional enum absent; null for a plain one
};

// A fixed number of doubles (a matrix row-major, a vector), reached through a getter and setter.
// Text: the numbers separated by spaces; JSON: an array. The spec's range bounds each number.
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

// A list of texts (each bounded in length by the spec's range), reached through a getter, a clear
// and an add that says why a text is not a next entry ("" when it is: a list of hex ids, of unique
// labels). Text form: the texts separated by commas; JSON: an array of strings.
struct TextsRef {
  std::function<std::vector<std::string>()> get;
  std::function<void()> clear;
  std::function<std::string(std::string_view)> add;
};

class Fields;

// A list of visitable structs (at most spec.max of them). Text form: "key[i].<member>=value"
// lines; JSON: an array of objects. The Fields of an element point into the list: use them
// before the list changes again.
struct ListRef {
  std::function<std::size_t()> size;
  std::function<void()> clear;
  std::function<void(Fields&)> append;                // a default element at the end, visited
  std::function<void(std::size_t, Fields&)> element;  // element i (< size()), visited
  std::function<void(Fields&)> prototype;             // a default element of its own, visited
};

// One form of a ChoiceRef.
struct Alternative {
  std::string name;
  std::function<bool()> held;              // the value has this form now
  std::function<void(Fields&)> visit;      // visits the value held (held() is true)
  std::function<void(Fields&)> choose;     // makes the value a default of this form, visits it
  std::function<void(Fields&)> prototype;  // a default of this form of its own, visited
};

// A value of one of several forms, each a visited struct: a std::variant, an optional struct,
// a matrix-or-mount. JSON: an object whose keys say the form (the form whose top-level keys it
// uses; a lone form is always meant); text form: "key.<member>=value". An optional one (clear
// set) may be absent: JSON null.
struct ChoiceRef {
  std::vector<Alternative> alternatives;
  std::function<void()> clear;  // holds no form; null when one is required
};

using ValueRef = std::variant<double*, std::int64_t*, int*, std::uint32_t*, std::uint16_t*, std::size_t*, bool*,
                              std::string*, EnumRef, NumbersRef, PathRef, TextRef, TextsRef, ListRef, ChoiceRef>;

// One form of a Target for Fields::add_choice: how to tell it is held, make it, visit it.
template <class Target>
struct Form {
  std::string name;
  std::function<bool(const Target&)> held;
  std::function<void(Target&)> make;
  std::function<void(Target&, Fields&)> visit;
};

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
  Fields& add(std::string_view key, std::vector<std::string>& v, Spec spec = {}) {
    return add_texts(
        key, [&v] { return v; }, [&v] { v.clear(); },
        [&v](std::string_view t) {
          v.emplace_back(t);
          return std::string();
        },
        spec);
  }
  Fields& add_texts(std::string_view key, std::function<std::vector<std::string>()> get, std::function<void()> clear,
                    std::function<std::string(std::string_view)> add, Spec spec = {}) {
    return push(key, TextsRef{std::move(get), std::move(clear), std::move(add)}, spec);
  }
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
    return push(key, enum_ref<E>(v, names), spec);
  }
  // An optional enum: absent is JSON null, an empty text.
  template <class E, class Names>
  Fields& add_optional_enum_of(std::string_view key, std::optional<E>& v, const Names& names, Spec spec = {}) {
    EnumRef ref = enum_ref<E>(v, names);
    ref.reset = [&v] { v.reset(); };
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
    for (auto& k : inner.kept_) kept_.push_back(std::move(k));
    return *this;
  }

  // A list of visitable structs; spec.max bounds its length.
  template <class T>
  Fields& add_list(std::string_view key, std::vector<T>& v, Spec spec = {}) {
    ListRef ref;
    ref.size = [&v] { return v.size(); };
    ref.clear = [&v] { v.clear(); };
    ref.append = [&v](Fields& f) { v.emplace_back().visit(f); };
    ref.element = [&v](std::size_t i, Fields& f) { v.at(i).visit(f); };
    ref.prototype = [](Fields& f) {
      auto element = std::make_shared<T>();
      element->visit(f);
      f.keep(std::move(element));
    };
    return push(key, std::move(ref), spec);
  }

  // A value of one of `forms`; `optional`: it may hold none (Target{} is then "none").
  template <class Target>
  Fields& add_choice(std::string_view key, Target& target, std::vector<Form<Target>> forms, bool optional, Spec spec = {}) {
    ChoiceRef ref;
    for (Form<Target>& form : forms) {
      Alternative a;
      a.name = form.name;
      a.held = [&target, held = form.held] { return held(target); };
      a.visit = [&target, visit = form.visit](Fields& f) { visit(target, f); };
      a.choose = [&target, make = form.make, visit = form.visit](Fields& f) {
        make(target);
        visit(target, f);
      };
      a.prototype = [make = form.make, visit = form.visit](Fields& f) {
        auto scratch = std::make_shared<Target>();
        make(*scratch);
        visit(*scratch, f);
        f.keep(std::move(scratch));
      };
      ref.alternatives.push_back(std::move(a));
    }
    if (optional) ref.clear = [&target] { target = Target{}; };
    return push(key, std::move(ref), spec);
  }

  // An optional visitable struct: its keys under `key` when present, JSON null when absent.
  template <class T>
  Fields& add_optional(std::string_view key, std::optional<T>& v, Spec spec = {}) {
    return add_choice<std::optional<T>>(
        key, v,
        {{std::string(key), [](const std::optional<T>& o) { return o.has_value(); }, [](std::optional<T>& o) { o.emplace(); },
          [](std::optional<T>& o, Fields& f) { o->visit(f); }}},
        true, spec);
  }

  // Keeps `storage` alive as long as these fields (a prototype's scratch value).
  void keep(std::shared_ptr<const void> storage) { kept_.push_back(std::move(storage)); }

  const std::vector<Field>& list() const { return fields_; }
  std::vector<Field>& list() { return fields_; }
  // The field with this key, or null.
  const Field* find(std::string_view key) const;

private:
  // `v` is an E or a std::optional<E> (named "" when absent).
  template <class E, class Value, class Names>
  static EnumRef enum_ref(Value& v, const Names& names) {
    constexpr bool optional = std::is_same_v<Value, std::optional<E>>;
    std::vector<std::pair<E, std::string>> table;
    EnumRef ref;
    for (const auto& [value, name] : names) {
      table.emplace_back(value, std::string(name));
      ref.names.emplace_back(name);
    }
    ref.get = [&v, table] {
      for (const auto& entry : table)
        if (v == entry.first) return entry.second;
      return std::string(optional ? "" : "?");
    };
    ref.set = [&v, table](std::string_view name) {
      for (const auto& entry : table)
        if (entry.second == name) {
          v = entry.first;
          return true;
        }
      return false;
    };
    return ref;
  }
  Fields& push(std::string_view key, ValueRef value, const Spec& spec) {
    fields_.push_back(Field{std::string(key), std::move(value), spec});
    return *this;
  }
  std::vector<Field> fields_;
  std::vector<std::shared_ptr<const void>> kept_;
};

// The form of a std::variant holding T, visited under `prefix` ("" for T's own keys).
template <class T, class Variant>
Form<Variant> variant_form(std::string name, std::string prefix = "") {
  return {std::move(name), [](const Variant& v) { return std::holds_alternative<T>(v); }, [](Variant& v) { v = T{}; },
          [prefix](Variant& v, Fields& f) {
            if (prefix.empty()) std::get<T>(v).visit(f);
            else f.nest(prefix, std::get<T>(v));
          }};
}

// One "key=value" line per field, in visit order (a list's elements as "key[i].<member>", a
// choice's form held as "key.<member>"); doubles with 17 significant digits so that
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

// A number range as messages write it: "[0, 1]", "(0, 1]", "≥ 1", "< 5"; "" for none.
std::string interval_text(const Spec& spec);

// The top-level keys of one form of a choice ("anchor" for a form visited under "anchor"), and
// the forms as messages write them: "{cache, name} or {anchor}".
std::vector<std::string> form_keys(const Alternative& form);
std::string forms_text(const ChoiceRef& choice);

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
