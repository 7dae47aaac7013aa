#include "ave/base/options/options.hpp"
#include "ave/base/options/options_json.hpp"

#include "ave/base/core/error.hpp"

#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <optional>
#include <variant>
#include <algorithm>
#include <vector>
#include <cstdint>
#include <string>

namespace ave::base::options {
namespace {

enum class Colour { red, green };

struct Inner {
  double gain = 0.5;
  void visit(Fields& f) { f.add("gain", gain, {.min = 0, .max = 1, .doc = "a gain"}); }
};

// Every kind of member the idiom knows, once.
struct Example {
  double rate_hz = 100.0;
  std::int64_t window_ns = 2'000'000'000;
  int hits = 3;
  std::uint32_t repeats = 32;
  std::size_t capacity = 64;
  bool enabled = true;
  std::string name = "imu";
  Colour colour = Colour::green;
  std::array<double, 2> pair{1.0, 2.0};
  Inner inner;

  void visit(Fields& f) {
    f.add("rate_hz", rate_hz, {.unit = "Hz", .min = 0, .doc = "sample rate", .above_min = true})
        .add("window_ns", window_ns, {.unit = "ns", .min = 1, .doc = "window"})
        .add("hits", hits, {.min = 1, .max = 10, .doc = "hits"})
        .add("repeats", repeats, {.min = 2, .doc = "repeats"})
        .add("capacity", capacity, {.doc = "capacity"})
        .add("enabled", enabled, {.doc = "on or off"})
        .add("name", name, {.doc = "a name"})
        .add_enum("colour", colour, {{Colour::red, "red"}, {Colour::green, "green"}}, {.doc = "a colour"})
        .add_numbers(
            "pair", 2, [this] { return std::vector<double>(pair.begin(), pair.end()); },
            [this](const std::vector<double>& v) { pair = {v[0], v[1]}; }, {.unit = "m", .doc = "two numbers"})
        .nest("inner", inner);
  }
};

std::string error_of(const std::string& text) {
  try {
    from_text<Example>(text, "example.txt");
  } catch (const core::InputError& e) {
    EXPECT_EQ(e.input(), "example.txt");
    return e.what();
  }
  return "";
}

TEST(Options, TextListsEveryMemberInVisitOrder) {
  EXPECT_EQ(to_text(Example{}),
            "rate_hz=100\nwindow_ns=2000000000\nhits=3\nrepeats=32\ncapacity=64\nenabled=true\nname=imu\n"
            "colour=green\npair=1 2\ninner.gain=0.5\n");
}

TEST(Options, TextRoundTripsExactly) {
  Example e;
  e.rate_hz = 0.1 + 0.2;  // needs all 17 digits
  e.window_ns = 7;
  e.enabled = false;
  e.name = "phone 7";
  e.colour = Colour::red;
  e.pair = {1.0 / 3.0, -2.5e-7};
  e.inner.gain = 1.0;
  const Example back = from_text<Example>(to_text(e), "t");
  EXPECT_EQ(back.rate_hz, e.rate_hz);
  EXPECT_EQ(back.window_ns, e.window_ns);
  EXPECT_EQ(back.enabled, false);
  EXPECT_EQ(back.name, "phone 7");
  EXPECT_EQ(back.colour, Colour::red);
  EXPECT_EQ(back.pair, e.pair);
  EXPECT_EQ(to_text(back), to_text(e));
}

TEST(Options, ParsingSkipsCommentsAndBlanksAndKeepsWhatIsNotGiven) {
  const Example e = from_text<Example>("# header\n  hits = 7  # trailing\n\ninner.gain=0.25\n", "t");
  EXPECT_EQ(e.hits, 7);
  EXPECT_EQ(e.inner.gain, 0.25);
  EXPECT_EQ(e.rate_hz, 100.0);
}

TEST(Options, BadTextIsAnInputErrorNamingSourceLineAndKey) {
  EXPECT_NE(error_of("hits=3\nnovalue\n").find("line 2: expected key=value"), std::string::npos);
  EXPECT_NE(error_of("hitz=3\n").find("unknown option 'hitz' (did you mean 'hits'?)"), std::string::npos);
  EXPECT_NE(error_of("hits=3\nhits=4\n").find("given twice"), std::string::npos);
  EXPECT_NE(error_of("hits=1.5\n").find("bad value '1.5' for hits"), std::string::npos);
  EXPECT_NE(error_of("rate_hz=nan\n").find("bad value"), std::string::npos);
  EXPECT_NE(error_of("enabled=yes\n").find("bad value 'yes' for enabled"), std::string::npos);
  EXPECT_NE(error_of("colour=blue\n").find("red, green"), std::string::npos);
  EXPECT_NE(error_of("pair=1 2 3\n").find("2 numbers"), std::string::npos);
  EXPECT_NE(error_of("repeats=-1\n").find("bad value"), std::string::npos);
  EXPECT_NE(error_of("repeats=99999999999\n").find("bad value"), std::string::npos);
}

TEST(Options, RangesAreCheckedOnParseWithOpenAndClosedEnds) {
  EXPECT_NE(error_of("hits=11\n").find("hits = 11 is outside [1, 10]"), std::string::npos);
  EXPECT_NE(error_of("rate_hz=0\n").find("rate_hz = 0 is outside > 0"), std::string::npos);
  EXPECT_NE(error_of("inner.gain=1.5\n").find("inner.gain = 1.5 is outside [0, 1]"), std::string::npos);
  EXPECT_EQ(error_of("hits=10\nrate_hz=1e-300\n"), "");
  Example e;
  e.repeats = 1;
  EXPECT_EQ(range_problem(e), "repeats = 1 is outside ≥ 2");
  EXPECT_EQ(range_problem(Example{}), "");
}

TEST(Options, JsonNestsPrefixesAndRoundTrips) {
  Example e;
  e.colour = Colour::red;
  e.inner.gain = 0.75;
  const nlohmann::json j = to_json(e);
  EXPECT_EQ(j["inner"]["gain"], 0.75);
  EXPECT_EQ(j["colour"], "red");
  EXPECT_EQ(j["pair"], nlohmann::json::array({1.0, 2.0}));
  EXPECT_EQ(j["window_ns"], 2'000'000'000);
  Example back;
  back.colour = Colour::green;
  Fields f;
  back.visit(f);
  from_json(f, j, "j");
  EXPECT_EQ(to_text(back), to_text(e));
}

TEST(Options, BadJsonIsAnInputErrorNamingTheKey) {
  auto fails = [](const char* text) -> std::string {
    Example e;
    Fields f;
    e.visit(f);
    try {
      from_json(f, nlohmann::json::parse(text), "config.json");
    } catch (const core::InputError& err) {
      EXPECT_EQ(err.input(), "config.json");
      return err.what();
    }
    return "";
  };
  EXPECT_NE(fails(R"({"hitz": 3})").find("did you mean 'hits'"), std::string::npos);
  EXPECT_NE(fails(R"({"inner": {"gian": 1}})").find("inner.gian: unknown key (did you mean 'gain'?)"), std::string::npos);
  EXPECT_NE(fails(R"({"hits": 2.5})").find("hits: expected an integer"), std::string::npos);
  EXPECT_NE(fails(R"({"hits": 3.0})").find("hits: expected an integer, got 3.0"), std::string::npos);
  EXPECT_NE(fails(R"({"hits": "3"})").find("hits: expected an integer"), std::string::npos);
  EXPECT_NE(fails(R"({"repeats": 5000000000})").find("out of range"), std::string::npos);
  EXPECT_NE(fails(R"({"hits": 50})").find("hits: 50 is out of range [1, 10]"), std::string::npos);
  EXPECT_NE(fails(R"({"enabled": 1})").find("enabled: expected true or false"), std::string::npos);
  EXPECT_NE(fails(R"({"pair": [1]})").find("pair: expected 2 numbers, got 1"), std::string::npos);
  EXPECT_NE(fails(R"({"inner": 3})").find("inner: expected an object"), std::string::npos);
  EXPECT_NE(fails(R"([1])").find("expected an object"), std::string::npos);
  EXPECT_EQ(fails(R"({"inner": {}})"), "");
}

struct Files {
  std::filesystem::path store = "/var/lib/x.db";
  std::optional<std::filesystem::path> model;
  std::string mode = "0660";
  std::vector<std::string> classes;
  std::string label = "a";
  void visit(Fields& f) {
    f.add("store", store)
        .add("model", model)
        .add_text("mode", [this] { return mode; },
                  [this](std::string_view s) -> std::string {
                    if (s.size() != 4) return "not 4 digits";
                    mode = std::string(s);
                    return "";
                  })
        .add("classes", classes)
        .add("label", label, {.min = 1, .max = 3});
  }
};

TEST(Options, PathsResolveAgainstTheBaseFolderTextsAndListsRoundTrip) {
  Files f;
  Fields fields;
  f.visit(fields);
  from_json(fields, nlohmann::json::parse(R"({"store": "data/x.db", "model": "../m.onnx", "mode": "0640",
                                              "classes": ["person", "car"]})"),
            "c.json", "", {"/etc/aved", {}});
  EXPECT_EQ(f.store, "/etc/aved/data/x.db");
  EXPECT_EQ(f.model, std::filesystem::path("/etc/m.onnx"));
  EXPECT_EQ(f.mode, "0640");
  EXPECT_EQ(f.classes, (std::vector<std::string>{"person", "car"}));
  const nlohmann::json j = to_json(f);
  EXPECT_EQ(j["model"], "/etc/m.onnx");
  Files back;
  Fields back_fields;
  back.visit(back_fields);
  from_json(back_fields, j, "c.json");
  EXPECT_EQ(to_text(back), to_text(f));
  from_json(back_fields, nlohmann::json::parse(R"({"model": null})"), "c.json");
  EXPECT_FALSE(back.model.has_value());
  EXPECT_EQ(to_json(back)["model"], nullptr);
}

TEST(Options, BadPathsTextsAndListsNameTheKey) {
  auto fails = [](const char* text) -> std::string {
    Files f;
    Fields fields;
    f.visit(fields);
    try {
      from_json(fields, nlohmann::json::parse(text), "c.json", "section", {"/etc", {"skipped"}});
    } catch (const core::InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(fails(R"({"store": ""})"), "c.json: section.store: must not be empty");
  EXPECT_EQ(fails(R"({"store": 5})"), "c.json: section.store: expected a string, got a number");
  EXPECT_EQ(fails(R"({"mode": "06600"})"), "c.json: section.mode: not 4 digits");
  EXPECT_EQ(fails(R"({"classes": ["a", 3]})"), "c.json: section.classes[1]: expected a string, got a number");
  EXPECT_EQ(fails(R"({"label": ""})"), "c.json: section.label: must not be empty");
  EXPECT_EQ(fails(R"({"label": "abcd"})"), "c.json: section.label: must be 1..3 characters");
  EXPECT_EQ(fails(R"({"skipped": {"anything": 1}})"), "");
}

TEST(Options, MarkdownTableHasARowPerKeyWithUnitRangeAndDefault) {
  const std::string table = markdown_table(Example{});
  EXPECT_EQ(table.rfind("| key | type | unit | range | default | meaning |\n|---|---|---|---|---|---|\n", 0), 0u);
  EXPECT_NE(table.find("| `rate_hz` | number | Hz | > 0 | `100` | sample rate |\n"), std::string::npos) << table;
  EXPECT_NE(table.find("| `hits` | integer |  | [1, 10] | `3` | hits |\n"), std::string::npos) << table;
  EXPECT_NE(table.find("| `colour` | name |  | red, green | `green` | a colour |\n"), std::string::npos) << table;
  EXPECT_NE(table.find("| `inner.gain` | number |  | [0, 1] | `0.5` | a gain |\n"), std::string::npos) << table;
}

// Lists, choices, optional structs and enums, required keys, checked lists of texts.
struct Anchor {
  double lat_deg = 0.0;
  double h_m = 0.0;
  void visit(Fields& f) {
    f.add("lat_deg", lat_deg, {.unit = "deg", .min = -90, .max = 90, .doc = "latitude", .required = true})
        .add("h_m", h_m, {.unit = "m", .doc = "height"});
  }
};
struct Cache {
  std::string file;
  std::string name = "x";
  void visit(Fields& f) { f.add("file", file, {.min = 1, .required = true}).add("name", name); }
};
struct Entry {
  std::string id;
  std::optional<Colour> colour;
  std::optional<Inner> inner;
  std::array<double, 3> t{0, 0, 0};
  void visit(Fields& f) {
    f.add("id", id, {.min = 1, .required = true})
        .add_optional_enum_of("colour", colour, std::array<std::pair<Colour, const char*>, 2>{{{Colour::red, "red"}, {Colour::green, "green"}}})
        .add_optional("inner", inner)
        .add_numbers(
            "t", 3, [this] { return std::vector<double>(t.begin(), t.end()); }, [this](const std::vector<double>& v) { t = {v[0], v[1], v[2]}; },
            {.unit = "m", .min = -1, .max = 1});
  }
};
struct Composite {
  std::variant<std::monostate, Cache, Anchor> world;
  std::vector<Entry> entries;
  std::vector<std::uint16_t> ids{0x18d1};
  void visit(Fields& f) {
    f.add_choice("world", world,
                 {variant_form<Cache, decltype(world)>("cache"), variant_form<Anchor, decltype(world)>("anchor", "anchor")},
                 true, {.doc = "where"})
        .add_list("entries", entries, {.max = 2, .doc = "the entries"})
        .add_texts(
            "ids", [this] {
              std::vector<std::string> out;
              for (auto id : ids) out.push_back(std::to_string(id));
              return out;
            },
            [this] { ids.clear(); },
            [this](std::string_view t) -> std::string {
              if (t.size() != 4) return "not 4 digits";
              const auto id = static_cast<std::uint16_t>(std::stoul(std::string(t)));
              if (std::find(ids.begin(), ids.end(), id) != ids.end()) return "listed twice";
              ids.push_back(id);
              return "";
            });
  }
};

std::string composite_error(const char* text) {
  Composite c;
  Fields fields;
  c.visit(fields);
  try {
    from_json(fields, nlohmann::json::parse(text), "c.json");
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Options, ListsAndChoicesReadWriteAndRoundTrip) {
  Composite c;
  Fields fields;
  c.visit(fields);
  from_json(fields, nlohmann::json::parse(R"({"world": {"anchor": {"lat_deg": 48.1}},
      "entries": [{"id": "a", "colour": "red", "inner": {"gain": 0.25}}, {"id": "b", "t": [0.5, 0, -1]}],
      "ids": ["1000", "2000"]})"), "c.json");
  ASSERT_TRUE(std::holds_alternative<Anchor>(c.world));
  EXPECT_EQ(std::get<Anchor>(c.world).lat_deg, 48.1);
  ASSERT_EQ(c.entries.size(), 2u);
  EXPECT_EQ(c.entries[0].colour, Colour::red);
  ASSERT_TRUE(c.entries[0].inner);
  EXPECT_EQ(c.entries[0].inner->gain, 0.25);
  EXPECT_FALSE(c.entries[1].colour);
  EXPECT_FALSE(c.entries[1].inner);
  EXPECT_EQ(c.entries[1].t[0], 0.5);
  EXPECT_EQ(c.ids, (std::vector<std::uint16_t>{1000, 2000}));

  const nlohmann::json j = to_json(c);
  EXPECT_EQ(j["entries"][1]["colour"], nullptr);
  EXPECT_EQ(j["entries"][1]["inner"], nullptr);
  EXPECT_EQ(j["world"]["anchor"]["lat_deg"], 48.1);
  Composite back;
  Fields back_fields;
  back.visit(back_fields);
  from_json(back_fields, j, "c.json");
  EXPECT_EQ(to_json(back), j);

  // The text form reaches the same members.
  const std::string text = to_text(c);
  EXPECT_NE(text.find("world.anchor.lat_deg=48.100000000000001\n"), std::string::npos) << text;
  EXPECT_NE(text.find("entries[1].t=0.5 0 -1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("entries[0].inner.gain=0.25\n"), std::string::npos) << text;
  const Composite from = from_text<Composite>(text, "c.txt");
  EXPECT_EQ(to_json(from), j);
  const Composite switched = from_text<Composite>("world.file=a.bin\nentries[0].id=z\n", "c.txt");
  ASSERT_TRUE(std::holds_alternative<Cache>(switched.world));
  EXPECT_EQ(std::get<Cache>(switched.world).file, "a.bin");
  ASSERT_EQ(switched.entries.size(), 1u);
  EXPECT_THROW(from_text<Composite>("entries[1].id=z\n", "c.txt"), core::InputError);  // [0] comes first

  // Null clears an optional choice.
  from_json(back_fields, nlohmann::json::parse(R"({"world": null})"), "c.json");
  EXPECT_TRUE(std::holds_alternative<std::monostate>(back.world));
}

TEST(Options, BadListsAndChoicesNameThePath) {
  EXPECT_EQ(composite_error(R"({"world": {}})"), "c.json: world: give exactly one of {file, name} or {anchor}");
  EXPECT_EQ(composite_error(R"({"world": {"file": "a", "anchor": {"lat_deg": 1}}})"),
            "c.json: world: give exactly one of {file, name} or {anchor}");
  EXPECT_EQ(composite_error(R"({"world": {"anchr": {}}})"), "c.json: world.anchr: unknown key (did you mean 'anchor'?)");
  EXPECT_EQ(composite_error(R"({"world": {"name": "w"}})"), "c.json: world.file: is required");
  EXPECT_EQ(composite_error(R"({"world": {"anchor": {"h_m": 1}}})"), "c.json: world.anchor.lat_deg: is required");
  EXPECT_EQ(composite_error(R"({"world": {"anchor": {"lat_deg": 91}}})"),
            "c.json: world.anchor.lat_deg: 91 is out of range [-90, 90] deg");
  EXPECT_EQ(composite_error(R"({"entries": {}})"), "c.json: entries: expected an array, got an object");
  EXPECT_EQ(composite_error(R"({"entries": [{"id": "a"}, {"id": "b"}, {"id": "c"}]})"),
            "c.json: entries: 3 entries; at most 2 are allowed");
  EXPECT_EQ(composite_error(R"({"entries": [{"id": "a"}, {}]})"), "c.json: entries[1].id: is required");
  EXPECT_EQ(composite_error(R"({"entries": [{"id": "a", "colour": "blue"}]})"),
            "c.json: entries[0].colour: 'blue' is not one of red|green");
  EXPECT_EQ(composite_error(R"({"entries": [{"id": "a", "inner": {"gain": 2}}]})"),
            "c.json: entries[0].inner.gain: 2 is out of range [0, 1]");
  EXPECT_EQ(composite_error(R"({"entries": [{"id": "a", "t": [0, 0, 5]}]})"), "c.json: entries[0].t[2]: 5 is out of range [-1, 1] m");
  EXPECT_EQ(composite_error(R"({"entries": [{"id": "a", "t": [0, "0", 0]}]})"), "c.json: entries[0].t[1]: expected a number, got a string");
  EXPECT_EQ(composite_error(R"({"entries": [{"id": "a", "t": "0"}]})"), "c.json: entries[0].t: expected 3 numbers, got a string");
  EXPECT_EQ(composite_error(R"({"entries": [{"id": "a", "idd": 1}]})"), "c.json: entries[0].idd: unknown key (did you mean 'id'?)");
  EXPECT_EQ(composite_error(R"({"ids": ["1000", "1000"]})"), "c.json: ids[1]: listed twice");
  EXPECT_EQ(composite_error(R"({"ids": ["100"]})"), "c.json: ids[0]: not 4 digits");
}

TEST(Options, MarkdownTableListsTheMembersOfListsAndForms) {
  const std::string table = markdown_table(Composite{});
  EXPECT_NE(table.find("| `world` | one of |  | {file, name} or {anchor} | absent | where |\n"), std::string::npos) << table;
  EXPECT_NE(table.find("| `world.anchor.lat_deg` | number | deg | [-90, 90] | required | latitude |\n"), std::string::npos) << table;
  EXPECT_NE(table.find("| `entries` | list |  | ≤ 2 entries | `[]` | the entries |\n"), std::string::npos) << table;
  EXPECT_NE(table.find("| `entries[i].colour` | name |  | red, green | absent |  |\n"), std::string::npos) << table;
  EXPECT_NE(table.find("| `entries[i].inner.gain` | number |  | [0, 1] | `0.5` | a gain |\n"), std::string::npos) << table;
  EXPECT_NE(table.find("| `entries[i].t` | numbers | m | 3 numbers in [-1, 1] | `0 0 0` |  |\n"), std::string::npos) << table;
}

} // namespace
} // namespace ave::base::options
