// interpret_building_tags: each S3DB rule, the defaults table, warnings, and invariants over a
// broad hand-written tag sweep and over every building and part in Monaco's OSM data.
#include "ave/base/core/error.hpp"
#include "ave/world/shape/s3db_tags.hpp"
#include "test_support.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace ave::world {
namespace {

using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::SizeIs;
using ::testing::StartsWith;

model::BuildingShape building(const model::Tags& tags) { return shape::interpret_building_tags(tags, false); }
model::BuildingShape part(const model::Tags& tags) { return shape::interpret_building_tags(tags, true); }

// The guarantees of interpret_building_tags, for any tags.
void expect_invariants(const model::BuildingShape& s, const std::string& context) {
  EXPECT_TRUE(std::isfinite(s.height_m) && std::isfinite(s.min_height_m) && std::isfinite(s.roof_height_m))
      << context;
  EXPECT_GE(s.min_height_m, 0.0) << context;
  EXPECT_LT(s.min_height_m, s.height_m) << context;
  EXPECT_GE(s.roof_height_m, 0.0) << context;
  EXPECT_LE(s.roof_height_m, s.height_m - s.min_height_m + 1e-9) << context;
  if (s.roof_shape == model::RoofShape::flat) {
    EXPECT_EQ(s.roof_height_m, 0.0) << context;
  }
  if (s.roof_direction_rad) {
    EXPECT_GE(*s.roof_direction_rad, 0.0) << context;
    EXPECT_LT(*s.roof_direction_rad, 2.0 * std::numbers::pi) << context;
  }
}

// The same checks without gtest's per-assertion cost, for the big sweep.
bool invariants_hold(const model::BuildingShape& s) {
  return std::isfinite(s.height_m) && std::isfinite(s.min_height_m) && std::isfinite(s.roof_height_m) &&
         s.min_height_m >= 0.0 && s.min_height_m < s.height_m && s.roof_height_m >= 0.0 &&
         s.roof_height_m <= s.height_m - s.min_height_m + 1e-9 &&
         (s.roof_shape != model::RoofShape::flat || s.roof_height_m == 0.0);
}

TEST(Interpret, TaggedHeightIsTotalHeight) {
  const auto s = building({{"building", "yes"}, {"height", "12.5"}, {"building:levels", "10"}});
  EXPECT_DOUBLE_EQ(s.height_m, 12.5);  // height wins over levels
  EXPECT_DOUBLE_EQ(s.min_height_m, 0.0);
  EXPECT_DOUBLE_EQ(s.roof_height_m, 0.0);
  EXPECT_EQ(s.height_source, model::HeightSource::tagged_height);
  EXPECT_THAT(s.warnings, IsEmpty());
}

TEST(Interpret, HeightWithUnits) {
  EXPECT_NEAR(building({{"building", "yes"}, {"height", "40'"}}).height_m, 12.192, 1e-9);
  EXPECT_DOUBLE_EQ(building({{"building", "yes"}, {"height", "12 m"}}).height_m, 12.0);
}

TEST(Interpret, LevelsGiveHeight) {
  const auto s = building({{"building", "apartments"}, {"building:levels", "4"}});
  EXPECT_DOUBLE_EQ(s.height_m, 12.0);
  EXPECT_EQ(s.height_source, model::HeightSource::levels);
  EXPECT_THAT(s.warnings, IsEmpty());
}

TEST(Interpret, LevelHeightComesFromDefaults) {
  shape::ShapeDefaults d;
  d.level_height_m = 2.5;
  EXPECT_DOUBLE_EQ(shape::interpret_building_tags({{"building:levels", "4"}}, false, d).height_m, 10.0);
}

TEST(Interpret, RoofLevelsAddToDerivedHeight) {
  const auto s = building({{"building", "school"}, {"building:levels", "3"}, {"roof:levels", "1"}});
  EXPECT_DOUBLE_EQ(s.height_m, 12.0);        // 3 storeys + 1 roof storey
  EXPECT_DOUBLE_EQ(s.roof_height_m, 0.0);    // but a flat roof has no roof geometry
  const auto p = part({{"building:part", "yes"}, {"building:levels", "11"}, {"roof:levels", "0.5"},
                       {"roof:shape", "pyramidal"}});
  EXPECT_DOUBLE_EQ(p.height_m, 34.5);
  EXPECT_DOUBLE_EQ(p.roof_height_m, 1.5);
  EXPECT_EQ(p.roof_shape, model::RoofShape::pyramidal);
  EXPECT_EQ(p.height_source, model::HeightSource::levels);
}

TEST(Interpret, RoofHeightTaggedWinsOverRoofLevels) {
  const auto s = building({{"building:levels", "2"}, {"roof:levels", "2"}, {"roof:height", "2 m"},
                           {"roof:shape", "gabled"}});
  EXPECT_DOUBLE_EQ(s.roof_height_m, 2.0);
  EXPECT_DOUBLE_EQ(s.height_m, 8.0);
}

TEST(Interpret, RoofInsideTaggedHeight) {
  const auto s = building({{"height", "10"}, {"roof:height", "4"}, {"roof:shape", "hipped"}});
  EXPECT_DOUBLE_EQ(s.height_m, 10.0);
  EXPECT_DOUBLE_EQ(s.roof_height_m, 4.0);
  EXPECT_THAT(s.warnings, IsEmpty());
}

TEST(Interpret, DefaultPitchedRoof) {
  shape::ShapeDefaults d;
  // Derived height: the default roof goes on top of the storeys.
  const auto a = shape::interpret_building_tags({{"building:levels", "2"}, {"roof:shape", "gabled"}}, false, d);
  EXPECT_DOUBLE_EQ(a.roof_height_m, d.pitched_roof_height_m);
  EXPECT_DOUBLE_EQ(a.height_m, 6.0 + d.pitched_roof_height_m);
  // Tagged height: the default roof fits inside, at most half of it.
  const auto b = shape::interpret_building_tags({{"height", "4"}, {"roof:shape", "gabled"}}, false, d);
  EXPECT_DOUBLE_EQ(b.height_m, 4.0);
  EXPECT_DOUBLE_EQ(b.roof_height_m, 2.0);
  const auto c = shape::interpret_building_tags({{"height", "30"}, {"roof:shape", "dome"}}, false, d);
  EXPECT_DOUBLE_EQ(c.roof_height_m, d.pitched_roof_height_m);
  EXPECT_THAT(b.warnings, IsEmpty());  // a defaulted roof is not a tagging error
}

TEST(Interpret, MinHeightIsBottomOfVolume) {
  const auto s = part({{"building:part", "yes"}, {"height", "30"}, {"min_height", "10 m"}});
  EXPECT_DOUBLE_EQ(s.min_height_m, 10.0);
  EXPECT_DOUBLE_EQ(s.height_m, 30.0);
}

TEST(Interpret, MinLevelGivesMinHeight) {
  // Monaco: building:levels=2, building:min_level=1 on a building.
  const auto s = building({{"building", "apartments"}, {"building:levels", "2"}, {"building:min_level", "1"}});
  EXPECT_DOUBLE_EQ(s.min_height_m, 3.0);
  EXPECT_DOUBLE_EQ(s.height_m, 6.0);
  // min_height wins over building:min_level.
  const auto t = part({{"building:levels", "5"}, {"building:min_level", "2"}, {"min_height", "4"}});
  EXPECT_DOUBLE_EQ(t.min_height_m, 4.0);
}

TEST(Interpret, MinLevelUsesTaggedStoreyHeight) {
  // Monaco: height=62, building:levels=18, building:min_level=1: storeys are 62/18 m high.
  const auto s = building({{"building", "apartments"}, {"height", "62"}, {"building:levels", "18"},
                           {"building:min_level", "1"}});
  EXPECT_NEAR(s.min_height_m, 62.0 / 18.0, 1e-12);
  // With roof storeys, the tagged height covers them too.
  const auto t = part({{"height", "24"}, {"building:levels", "6"}, {"roof:levels", "2"}, {"building:min_level", "2"}});
  EXPECT_DOUBLE_EQ(t.min_height_m, 6.0);
  // With roof:height, the storeys share the walls below it.
  const auto u = part({{"height", "24"}, {"roof:height", "4"}, {"building:levels", "5"},
                       {"building:min_level", "1"}, {"roof:shape", "gabled"}});
  EXPECT_DOUBLE_EQ(u.min_height_m, 4.0);
}

TEST(Interpret, PartWithOnlyMinLevelGetsAStoreyAboveIt) {
  const auto s = part({{"building:part", "yes"}, {"building:min_level", "1"}});
  EXPECT_DOUBLE_EQ(s.min_height_m, 3.0);
  EXPECT_GT(s.height_m, s.min_height_m);
  EXPECT_EQ(s.height_source, model::HeightSource::default_for_type);
  EXPECT_THAT(s.warnings, IsEmpty());
  const auto t = part({{"building:part", "yes"}, {"building:min_level", "7"}});
  EXPECT_DOUBLE_EQ(t.min_height_m, 21.0);
  EXPECT_DOUBLE_EQ(t.height_m, 24.0);
}

TEST(Interpret, RoofShapes) {
  const std::vector<std::pair<std::string, model::RoofShape>> shapes = {
      {"flat", model::RoofShape::flat},         {"skillion", model::RoofShape::skillion},   {"gabled", model::RoofShape::gabled},
      {"half-hipped", model::RoofShape::half_hipped}, {"half_hipped", model::RoofShape::half_hipped},
      {"hipped", model::RoofShape::hipped},     {"pyramidal", model::RoofShape::pyramidal}, {"dome", model::RoofShape::dome},
      {"onion", model::RoofShape::onion},       {"round", model::RoofShape::round},         {"gambrel", model::RoofShape::gambrel},
      {"mansard", model::RoofShape::mansard},   {"saltbox", model::RoofShape::saltbox},     {"cone", model::RoofShape::cone},
      {"Gabled", model::RoofShape::gabled},
  };
  for (const auto& [value, shape] : shapes) {
    const auto s = building({{"building", "house"}, {"roof:shape", value}});
    EXPECT_EQ(s.roof_shape, shape) << value;
    EXPECT_THAT(s.warnings, IsEmpty()) << value;
    if (shape != model::RoofShape::flat) {
      EXPECT_GT(s.roof_height_m, 0.0) << value;
    }
  }
}

TEST(Interpret, UnknownRoofShapeFallsBackToFlatWithWarning) {
  for (const std::string value : {"many", "crosspitched", "", "gabled;hipped"}) {
    const auto s = building({{"building", "public"}, {"height", "11"}, {"roof:shape", value}});
    EXPECT_EQ(s.roof_shape, model::RoofShape::flat) << value;
    EXPECT_DOUBLE_EQ(s.roof_height_m, 0.0);
    ASSERT_THAT(s.warnings, SizeIs(1)) << value;
    EXPECT_THAT(s.warnings[0], StartsWith("roof:shape=" + value + ": "));
  }
}

TEST(Interpret, RoofDirectionAndOrientation) {
  const auto s = part({{"roof:shape", "half-hipped"}, {"roof:direction", "SW"}, {"roof:orientation", "across"}});
  ASSERT_TRUE(s.roof_direction_rad.has_value());
  EXPECT_NEAR(*s.roof_direction_rad, 225.0 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_EQ(s.roof_orientation, model::RoofOrientation::across);
  const auto t = building({{"roof:shape", "skillion"}, {"roof:direction", "90"}});
  EXPECT_NEAR(*t.roof_direction_rad, std::numbers::pi / 2.0, 1e-12);
  EXPECT_EQ(t.roof_orientation, model::RoofOrientation::along);
  EXPECT_FALSE(building({{"roof:shape", "gabled"}}).roof_direction_rad.has_value());

  const auto bad = building({{"roof:direction", "up"}, {"roof:orientation", "sideways"}});
  EXPECT_FALSE(bad.roof_direction_rad.has_value());
  EXPECT_EQ(bad.roof_orientation, model::RoofOrientation::along);
  ASSERT_THAT(bad.warnings, SizeIs(2));
  EXPECT_THAT(bad.warnings[0], StartsWith("roof:direction=up: "));
  EXPECT_THAT(bad.warnings[1], StartsWith("roof:orientation=sideways: "));
}

TEST(Interpret, ColoursAndMaterials) {
  const auto s = building({{"building:colour", "white"}, {"colour", "red"}, {"roof:colour", "#BDB9BA"},
                           {"building:material", "plaster"}, {"roof:material", "roof_tiles"}});
  EXPECT_EQ(s.building_colour, (model::Rgb8{255, 255, 255}));  // building:colour wins over colour
  EXPECT_EQ(s.roof_colour, (model::Rgb8{0xBD, 0xB9, 0xBA}));
  EXPECT_EQ(s.building_material, "plaster");
  EXPECT_EQ(s.roof_material, "roof_tiles");
  EXPECT_EQ(building({{"colour", "red"}}).building_colour, (model::Rgb8{255, 0, 0}));
  const auto none = building({{"building", "yes"}});
  EXPECT_FALSE(none.building_colour.has_value());
  EXPECT_FALSE(none.roof_colour.has_value());
  EXPECT_THAT(none.building_material, IsEmpty());

  const auto bad = building({{"building:colour", "sparkly"}, {"colour", "blue"}, {"roof:colour", "#12"}});
  EXPECT_EQ(bad.building_colour, (model::Rgb8{0, 0, 255}));  // falls back to colour
  EXPECT_FALSE(bad.roof_colour.has_value());
  ASSERT_THAT(bad.warnings, SizeIs(2));
  EXPECT_THAT(bad.warnings[0], StartsWith("building:colour=sparkly: "));
  EXPECT_THAT(bad.warnings[1], StartsWith("roof:colour=#12: "));
}

TEST(Interpret, DefaultsByType) {
  const shape::ShapeDefaults d;
  for (const auto& [type, levels] : std::vector<std::pair<std::string, double>>{
           {"house", 2}, {"detached", 2}, {"semidetached_house", 2}, {"apartments", 4}, {"residential", 3},
           {"commercial", 3}, {"retail", 2}, {"office", 5}, {"industrial", 3}, {"warehouse", 3},
           {"church", 5}, {"garage", 1}, {"garages", 1}, {"shed", 1}, {"hut", 1}, {"kiosk", 1}, {"yes", 3}}) {
    const auto s = building({{"building", type}});
    EXPECT_DOUBLE_EQ(s.height_m, levels * d.level_height_m) << type;
    EXPECT_DOUBLE_EQ(s.min_height_m, 0.0) << type;
    EXPECT_EQ(s.height_source, model::HeightSource::default_for_type) << type;
    EXPECT_THAT(s.warnings, IsEmpty()) << type;
  }
  // Unknown and missing types use the row of "yes" without a warning: they are not errors.
  EXPECT_DOUBLE_EQ(building({{"building", "bâtiment_tertiaire"}}).height_m, 9.0);
  EXPECT_THAT(building({{"building", "spaceship"}}).warnings, IsEmpty());
  EXPECT_DOUBLE_EQ(building({}).height_m, 9.0);
  // A part takes its type from building:part=<type>, else from building=*.
  EXPECT_DOUBLE_EQ(part({{"building:part", "house"}}).height_m, 6.0);
  EXPECT_DOUBLE_EQ(part({{"building:part", "yes"}, {"building", "shed"}}).height_m, 3.0);
  EXPECT_DOUBLE_EQ(part({{"building:part", "yes"}}).height_m, 9.0);
}

TEST(Interpret, RoofOnlyStructures) {
  const shape::ShapeDefaults d;
  const auto roof = building({{"building", "roof"}});
  EXPECT_DOUBLE_EQ(roof.height_m, d.level_height_m);
  EXPECT_DOUBLE_EQ(roof.min_height_m, d.level_height_m - d.roof_structure_thickness_m);
  EXPECT_THAT(roof.warnings, IsEmpty());
  // Monaco: building=roof with building:levels=1 or 2.
  EXPECT_DOUBLE_EQ(building({{"building", "roof"}, {"building:levels", "2"}}).min_height_m, 5.5);
  // A roof-only structure with a pitched roof: the roof plus the slab under its eaves.
  const auto pitched = building({{"building", "carport"}, {"roof:shape", "gabled"}, {"roof:height", "1"}});
  EXPECT_DOUBLE_EQ(pitched.height_m, 4.0);
  EXPECT_DOUBLE_EQ(pitched.min_height_m, 4.0 - 1.0 - d.roof_structure_thickness_m);
  // building:levels=0 on a roof means "no storeys under it", not an error.
  const auto zero = building({{"building", "roof"}, {"building:levels", "0"}});
  EXPECT_THAT(zero.warnings, IsEmpty());
  EXPECT_DOUBLE_EQ(zero.height_m, d.level_height_m);
  // A tagged min_height wins.
  EXPECT_DOUBLE_EQ(building({{"building", "roof"}, {"height", "6"}, {"min_height", "2"}}).min_height_m, 2.0);
}

TEST(Interpret, WarnsAboutBadValues) {
  struct Case {
    model::Tags tags;
    std::string warning_prefix;
  };
  const std::vector<Case> cases = {
      {{{"height", "abc"}}, "height=abc: not a number"},
      {{{"height", "-5"}}, "height=-5: negative"},
      {{{"height", "0"}}, "height=0: must be above 0"},
      {{{"height", "1,5"}}, "height=1,5: comma decimal separator"},
      {{{"height", "5000"}}, "height=5000: implausibly large"},
      {{{"height", "12 furlongs"}}, "height=12 furlongs: unknown unit"},
      {{{"min_height", "x"}}, "min_height=x: "},
      {{{"roof:height", "-1"}, {"roof:shape", "gabled"}}, "roof:height=-1: negative"},
      {{{"building:levels", "-2"}}, "building:levels=-2: negative"},
      {{{"building:levels", "four"}}, "building:levels=four: not a number"},
      {{{"building:levels", "3;4"}}, "building:levels=3;4: "},
      {{{"building:levels", "5000"}}, "building:levels=5000: implausibly large"},
      {{{"building:levels", "0"}}, "building:levels=0: no storeys"},
      {{{"building:min_level", "1.5.2"}}, "building:min_level=1.5.2: "},
      {{{"roof:levels", "many"}}, "roof:levels=many: "},
      {{{"height", "10"}, {"min_height", "10"}}, "min_height=10: not below the height"},
      {{{"height", "10"}, {"min_height", "20"}}, "min_height=20: not below the height (10 m)"},
      {{{"building:levels", "2"}, {"building:min_level", "3"}}, "building:min_level=3: not below the height"},
      {{{"height", "10"}, {"roof:height", "12"}, {"roof:shape", "dome"}}, "roof:height=12: roof taller"},
      {{{"height", "6"}, {"roof:levels", "3"}, {"roof:shape", "gabled"}}, "roof:levels=3: roof taller"},
  };
  for (const auto& c : cases) {
    const auto s = building(c.tags);
    ASSERT_THAT(s.warnings, SizeIs(1)) << c.warning_prefix;
    EXPECT_THAT(s.warnings[0], StartsWith(c.warning_prefix));
    expect_invariants(s, c.warning_prefix);
  }
}

TEST(Interpret, FallbacksAfterBadValues) {
  // A bad height falls back to the levels, then to the type.
  const auto a = building({{"building", "house"}, {"height", "abc"}, {"building:levels", "3"}});
  EXPECT_DOUBLE_EQ(a.height_m, 9.0);
  EXPECT_EQ(a.height_source, model::HeightSource::levels);
  const auto b = building({{"building", "house"}, {"height", "abc"}, {"building:levels", "x"}});
  EXPECT_DOUBLE_EQ(b.height_m, 6.0);
  EXPECT_EQ(b.height_source, model::HeightSource::default_for_type);
  EXPECT_THAT(b.warnings, SizeIs(2));
  // min_height >= height is dropped; a roof taller than the volume is clamped to it.
  const auto c = building({{"height", "10"}, {"min_height", "20"}});
  EXPECT_DOUBLE_EQ(c.min_height_m, 0.0);
  EXPECT_DOUBLE_EQ(c.height_m, 10.0);
  const auto d = part({{"height", "10"}, {"min_height", "4"}, {"roof:height", "8"}, {"roof:shape", "dome"}});
  EXPECT_DOUBLE_EQ(d.roof_height_m, 6.0);
  // A part that is all roof (a dome on a drum) is consistent: no warning.
  const auto e = part({{"height", "30"}, {"min_height", "20"}, {"roof:height", "10"}, {"roof:shape", "dome"}});
  EXPECT_DOUBLE_EQ(e.roof_height_m, 10.0);
  EXPECT_THAT(e.warnings, IsEmpty());
}

TEST(Interpret, RejectsInvalidDefaults) {
  shape::ShapeDefaults d;
  d.level_height_m = 0.0;
  EXPECT_THROW(shape::interpret_building_tags({}, false, d), base::core::InputError);
  d = {};
  d.roof_level_height_m = std::nan("");
  EXPECT_THROW(shape::validate_shape_defaults(d), base::core::InputError);
  d = {};
  d.max_default_roof_fraction = 1.5;
  EXPECT_THROW(shape::validate_shape_defaults(d), base::core::InputError);
  d = {};
  d.pitched_roof_height_m = 1e9;
  EXPECT_THROW(shape::validate_shape_defaults(d), base::core::InputError);
  d = {};
  d.roof_structure_thickness_m = -1.0;
  EXPECT_THROW(shape::validate_shape_defaults(d), base::core::InputError);
  EXPECT_NO_THROW(shape::validate_shape_defaults(shape::ShapeDefaults{}));
}

TEST(DefaultsTable, IsSortedCompleteAndPlausible) {
  const auto table = shape::building_type_defaults();
  ASSERT_FALSE(table.empty());
  for (std::size_t i = 0; i < table.size(); ++i) {
    if (i > 0) {
      EXPECT_LT(table[i - 1].type, table[i].type);
    }
    EXPECT_GE(table[i].levels, 1.0) << table[i].type;
    EXPECT_LE(table[i].levels, 10.0) << table[i].type;
    EXPECT_EQ(&shape::building_type_defaults_for(table[i].type), &table[i]);
    const auto s = building({{"building", std::string(table[i].type)}});
    expect_invariants(s, std::string(table[i].type));
    EXPECT_THAT(s.warnings, IsEmpty()) << table[i].type;
    EXPECT_EQ(table[i].roof_only, s.min_height_m > 0.0) << table[i].type;
  }
  EXPECT_EQ(shape::building_type_defaults_for("no such type").type, "yes");
  EXPECT_TRUE(shape::building_type_defaults_for("roof").roof_only);
  EXPECT_TRUE(shape::building_type_defaults_for("carport").roof_only);
  EXPECT_FALSE(shape::building_type_defaults_for("house").roof_only);
}

// Every combination of a broad set of values, valid and not, for the height-related keys.
// (Unparsable values are covered by WarnsAboutBadValues; here they would only multiply the cases.)
TEST(Interpret, InvariantsOverTagSweep) {
  const std::vector<std::string> types = {"yes", "house", "roof", "xyz"};
  const std::vector<std::string> heights = {"", "12", "0", "3.5 m", "1,5"};
  const std::vector<std::string> min_heights = {"", "0", "5", "12"};
  const std::vector<std::string> levels = {"", "0", "3", "0.5", "200"};
  const std::vector<std::string> min_levels = {"", "1", "10"};
  const std::vector<std::string> roof_levels = {"", "0.5"};
  const std::vector<std::string> roof_heights = {"", "0", "2", "20"};
  const std::vector<std::string> roof_shapes = {"", "gabled", "many"};
  std::size_t count = 0;
  for (const auto& type : types)
    for (const auto& h : heights)
      for (const auto& mh : min_heights)
        for (const auto& l : levels)
          for (const auto& ml : min_levels)
            for (const auto& rl : roof_levels)
              for (const auto& rh : roof_heights)
                for (const auto& rs : roof_shapes) {
                  model::Tags tags{{"building", type}};
                  const auto put = [&](const char* key, const std::string& value) {
                    if (!value.empty()) tags[key] = value;
                  };
                  put("height", h);
                  put("min_height", mh);
                  put("building:levels", l);
                  put("building:min_level", ml);
                  put("roof:levels", rl);
                  put("roof:height", rh);
                  put("roof:shape", rs);
                  const auto s = shape::interpret_building_tags(tags, (count % 2) == 1);
                  ++count;
                  if (invariants_hold(s)) continue;
                  std::ostringstream context;
                  for (const auto& [k, v] : tags) context << k << '=' << v << ' ';
                  expect_invariants(s, context.str());
                  return;  // one broken case is enough to read
                }
  EXPECT_EQ(count, 4U * 5 * 4 * 5 * 3 * 2 * 4 * 3);
}

// --- Monaco: every building and building:part in ../shared, read with a minimal OSM XML scan.

std::string unescape_xml(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '&') {
      out.push_back(text[i]);
      continue;
    }
    const std::size_t end = text.find(';', i);
    const std::string_view entity = text.substr(i + 1, end - i - 1);
    if (entity == "lt") out.push_back('<');
    else if (entity == "gt") out.push_back('>');
    else if (entity == "amp") out.push_back('&');
    else if (entity == "quot") out.push_back('"');
    else if (entity == "apos") out.push_back('\'');
    else out.append(text.substr(i, end - i + 1));
    i = end;
  }
  return out;
}

// The tags of each <way> and <relation> (osmium writes one element or tag per line).
std::vector<model::Tags> read_way_and_relation_tags(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<model::Tags> objects;
  bool inside = false;
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("<way ") != std::string::npos || line.find("<relation ") != std::string::npos) {
      objects.emplace_back();
      inside = line.find("/>") == std::string::npos;
    } else if (line.find("</way>") != std::string::npos || line.find("</relation>") != std::string::npos) {
      inside = false;
    } else if (inside) {
      const std::size_t k = line.find("<tag k=\"");
      if (k == std::string::npos) continue;
      const std::size_t k_end = line.find('"', k + 8);
      const std::size_t v = line.find("v=\"", k_end);
      const std::size_t v_end = line.rfind('"');
      if (k_end == std::string::npos || v == std::string::npos || v_end <= v + 2) continue;
      objects.back()[unescape_xml(line.substr(k + 8, k_end - k - 8))] = unescape_xml(line.substr(v + 3, v_end - v - 3));
    }
  }
  return objects;
}

TEST(Interpret, MonacoBuildingsKeepInvariants) {
  AVE_REQUIRE_SHARED_FILE(osm, "data/geo/monaco-buildings.osm");
  const auto objects = read_way_and_relation_tags(osm);
  std::size_t buildings = 0, parts = 0, tagged = 0, from_levels = 0, many_warnings = 0;
  for (const auto& tags : objects) {
    const bool is_part = tags.contains("building:part") && !tags.contains("building");
    if (!is_part && !tags.contains("building")) continue;
    (is_part ? parts : buildings) += 1;
    const auto s = shape::interpret_building_tags(tags, is_part);
    std::ostringstream context;
    for (const auto& [k, v] : tags) context << k << '=' << v << ' ';
    expect_invariants(s, context.str());
    if (s.height_source == model::HeightSource::tagged_height) ++tagged;
    if (s.height_source == model::HeightSource::levels) ++from_levels;
    if (tags.contains("roof:shape") && tags.at("roof:shape") == "many") {
      ++many_warnings;
      EXPECT_THAT(s.warnings, ::testing::Contains(StartsWith("roof:shape=many: ")));
    }
    if (tags.contains("height")) {
      // Every height in Monaco is a plain number of metres (README: 5 to 170 m).
      EXPECT_EQ(s.height_source, model::HeightSource::tagged_height) << context.str();
      EXPECT_GE(s.height_m, 5.0);
      EXPECT_LE(s.height_m, 170.0);
    }
  }
  // monaco-buildings.osm holds 1,626 objects tagged building=* (the README's 1,700 counts the PBF)
  // and 52 tagged building:part=*, 2 of which are also tagged building=* and count as buildings.
  EXPECT_EQ(buildings, 1626U);
  EXPECT_EQ(parts, 50U);
  EXPECT_GE(tagged, 70U);
  EXPECT_GE(from_levels, 400U);
  EXPECT_EQ(many_warnings, 5U);
}

} // namespace
} // namespace ave::world
