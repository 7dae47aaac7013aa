// The reader on the real Monaco extract: PBF and XML agree, and every polygon that osmium-tool's
// own `osmium export` builds is one of our valid (not needs_repair) features.
#include "ave/world/osm/osm_reader.hpp"

#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <numeric>
#include <set>
#include <sstream>
#include <tuple>

namespace ave::world {
namespace {

std::set<model::OsmId> ids_of(const std::vector<osm::OsmFeature>& features, bool repair) {
  std::set<model::OsmId> ids;
  for (const auto& f : features) {
    if (f.needs_repair == repair) ids.insert(f.id);
  }
  return ids;
}

std::size_t with_holes(const std::vector<osm::OsmFeature>& features) {
  return static_cast<std::size_t>(std::count_if(features.begin(), features.end(), [](const osm::OsmFeature& f) {
    return std::any_of(f.polygons.begin(), f.polygons.end(), [](const osm::GeoPolygon& p) { return !p.holes.empty(); });
  }));
}

std::string counts_text(const std::map<std::string, std::size_t>& counts) {
  std::string out;
  for (const auto& [k, v] : counts) out += " " + k + "=" + std::to_string(v);
  return out.empty() ? " (none)" : out;
}

void print_summary(const std::string& name, const osm::OsmReadResult& r) {
  std::cout << name << ": " << r.buildings.size() << " buildings (" << with_holes(r.buildings) << " with holes, "
            << ids_of(r.buildings, true).size() << " need repair), " << r.parts.size() << " parts ("
            << ids_of(r.parts, true).size() << " need repair) from " << r.building_objects << " building and "
            << r.part_objects << " part objects\n  skipped:" << counts_text(r.skipped)
            << "\n  repaired:" << counts_text(r.repaired) << "\n  assembler problems:" << counts_text(r.assembler_problems)
            << "\n  read " << r.read_s << " s, assemble " << r.assemble_s << " s\n";
}

TEST(OsmReaderRealData, MonacoPbfAndXmlGiveTheSameFeatures) {
  AVE_REQUIRE_SHARED_FILE(pbf, "data/geo/monaco-latest.osm.pbf");
  AVE_REQUIRE_SHARED_FILE(xml, "data/geo/monaco-buildings.osm");
  const auto from_pbf = osm::read_osm_buildings(pbf);
  const auto from_xml = osm::read_osm_buildings(xml);
  print_summary("monaco-latest.osm.pbf", from_pbf);
  print_summary("monaco-buildings.osm", from_xml);

  // `osmium tags-filter -R ... wr/building` keeps 1,594 ways and 32 relations (the README's
  // "1,668 ways" is not what the file holds); wr/building:part keeps 51 ways and 1 relation, one
  // of them tagged building:part=no. OsmiumExportPolygonsAreOurValidFeatures recounts them.
  EXPECT_EQ(from_pbf.building_objects, 1626U);
  EXPECT_EQ(from_pbf.part_objects, 51U);
  EXPECT_EQ(from_pbf.building_objects + from_pbf.part_objects,
            from_pbf.buildings.size() + from_pbf.parts.size() +
                std::accumulate(from_pbf.skipped.begin(), from_pbf.skipped.end(), std::size_t{0},
                                [](std::size_t s, const auto& e) { return s + e.second; }));
  // README: 1,624 building objects assemble into valid polygons; about 30 polygons have inner rings.
  EXPECT_EQ(ids_of(from_pbf.buildings, false).size(), 1624U);
  EXPECT_GE(with_holes(from_pbf.buildings) + with_holes(from_pbf.parts), 20U);

  for (const bool repair : {false, true}) {
    EXPECT_EQ(ids_of(from_pbf.buildings, repair), ids_of(from_xml.buildings, repair));
    EXPECT_EQ(ids_of(from_pbf.parts, repair), ids_of(from_xml.parts, repair));
  }
  ASSERT_EQ(from_pbf.buildings.size(), from_xml.buildings.size());
  for (std::size_t i = 0; i < from_pbf.buildings.size(); ++i) {
    EXPECT_EQ(from_pbf.buildings[i].tags, from_xml.buildings[i].tags) << from_pbf.buildings[i].id.to_string();
    EXPECT_EQ(from_pbf.buildings[i].polygons.size(), from_xml.buildings[i].polygons.size());
  }
  EXPECT_EQ(from_pbf.skipped, from_xml.skipped);

  // All Monaco buildings lie in 7.409-7.440 E, 43.723-43.752 N (README).
  ASSERT_TRUE(from_pbf.bounds.has_value());
  EXPECT_GT(from_pbf.bounds->west_deg, 7.40);
  EXPECT_LT(from_pbf.bounds->east_deg, 7.45);
  EXPECT_GT(from_pbf.bounds->south_deg, 43.72);
  EXPECT_LT(from_pbf.bounds->north_deg, 43.76);
}

TEST(OsmReaderRealData, BboxFilterOnMonaco) {
  AVE_REQUIRE_SHARED_FILE(pbf, "data/geo/monaco-latest.osm.pbf");
  osm::OsmReadOptions options;
  options.bbox = osm::GeoBounds{7.415, 43.725, 7.425, 43.735};  // around Monaco-Ville
  const auto all = osm::read_osm_buildings(pbf);
  const auto some = osm::read_osm_buildings(pbf, options);
  EXPECT_GT(some.buildings.size(), 50U);
  EXPECT_LT(some.buildings.size(), all.buildings.size());
  EXPECT_EQ(some.buildings.size() + some.parts.size() + some.skipped.at("outside_bbox"),
            all.buildings.size() + all.parts.size());
}

// The ids of the features `osmium export` writes as polygons, split into buildings and parts by
// their tags as we classify them (building=no and building:part=no do not count).
struct OsmiumPolygons {
  std::set<model::OsmId> buildings;
  std::set<model::OsmId> parts;
};

OsmiumPolygons osmium_export_polygons(const std::filesystem::path& pbf, const ave::test::ScratchDir& dir) {
  const auto filtered = dir / "buildings.osm.pbf";
  const auto exported = dir / "buildings.geojsonseq";
  auto r = ave::test::run_process({"osmium", "tags-filter", "--overwrite", "-o", filtered.string(), pbf.string(),
                                   "wr/building", "wr/building:part"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = ave::test::run_process({"osmium", "export", "--overwrite", "-f", "geojsonseq", "--geometry-types=polygon",
                              "--add-unique-id=type_id", "-o", exported.string(), filtered.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;

  OsmiumPolygons out;
  std::ifstream in(exported);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.front() == '\x1e') line.erase(0, 1);  // RFC 8142 record separator
    if (line.empty()) continue;
    const auto feature = nlohmann::json::parse(line);
    // type_id ids of areas are "a" + osmium's area id: 2 * way id, or 2 * relation id + 1.
    const std::string id = feature.at("id").get<std::string>();
    EXPECT_EQ(id.front(), 'a') << id;
    const std::int64_t area_id = std::stoll(id.substr(1));
    const model::OsmId osm_id{area_id % 2 == 0 ? model::OsmType::way : model::OsmType::relation, area_id / 2};
    const auto& props = feature.at("properties");
    const auto tag = [&](const char* key) { return props.contains(key) ? props.at(key).get<std::string>() : "no"; };
    if (tag("building") != "no") out.buildings.insert(osm_id);
    if (tag("building:part") != "no") out.parts.insert(osm_id);
  }
  return out;
}

std::string some_ids(const std::set<model::OsmId>& ids) {
  std::string out;
  std::size_t n = 0;
  for (const auto& id : ids) {
    if (n++ == 10) return out + " ...";
    out += " " + id.to_string();
  }
  return out;
}

// Ways and relations whose tag `key` has a value other than "no", counted in osmium-tool's OPL
// output of `osmium tags-filter -R` (tags are the field starting with 'T', "k=v" joined by ',').
std::size_t osmium_tagged_objects(const std::filesystem::path& file, const std::string& key,
                                  const ave::test::ScratchDir& dir) {
  const auto opl = dir / (key == "building" ? "building.opl" : "part.opl");
  const auto r = ave::test::run_process(
      {"osmium", "tags-filter", "--overwrite", "-R", "-f", "opl", "-o", opl.string(), file.string(), "wr/" + key});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(opl);
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    if (line.empty() || (line[0] != 'w' && line[0] != 'r')) continue;
    std::istringstream fields(line);
    std::string field;
    while (fields >> field) {
      if (field[0] != 'T') continue;
      std::istringstream tags(field.substr(1));
      std::string tag;
      while (std::getline(tags, tag, ',')) {
        if (tag.rfind(key + "=", 0) == 0 && tag != key + "=no") ++n;
      }
    }
  }
  return n;
}

osm::OsmReadResult compare_with_osmium(const std::filesystem::path& file) {
  ave::test::ScratchDir dir;
  const OsmiumPolygons osmium = osmium_export_polygons(file, dir);
  const auto ours = osm::read_osm_buildings(file);
  print_summary(file.filename().string(), ours);
  EXPECT_EQ(ours.building_objects, osmium_tagged_objects(file, "building", dir));
  EXPECT_EQ(ours.part_objects, osmium_tagged_objects(file, "building:part", dir));

  for (const auto& [osmium_ids, features, what] :
       {std::tuple{&osmium.buildings, &ours.buildings, "buildings"}, std::tuple{&osmium.parts, &ours.parts, "parts"}}) {
    const std::set<model::OsmId> valid = ids_of(*features, false);
    const std::set<model::OsmId> repair = ids_of(*features, true);
    std::set<model::OsmId> merged;   // osmium writes a tagged outer way and its relation both
    std::set<model::OsmId> missing;  // osmium has it, we do not have it as a valid feature
    for (const auto& id : *osmium_ids) {
      if (ours.outer_ways_merged.count(id) != 0) {
        merged.insert(id);
      } else if (valid.count(id) == 0) {
        missing.insert(id);
      }
    }
    std::size_t ours_only = 0;  // valid features of ours that osmium does not export
    for (const auto& id : valid) ours_only += osmium_ids->count(id) == 0 ? 1U : 0U;
    std::cout << file.filename().string() << " " << what << ": osmium export " << osmium_ids->size()
              << " polygons; ours " << valid.size() << " valid + " << repair.size()
              << " needs_repair; osmium's merged into relations by us: " << merged.size()
              << "; valid ours not in osmium: " << ours_only << "\n";
    EXPECT_TRUE(missing.empty()) << what << " osmium has but we lack as valid:" << some_ids(missing);
    // None of osmium's polygons is among the ones we call broken.
    for (const auto& id : repair) EXPECT_EQ(osmium_ids->count(id), 0U) << id.to_string();
  }
  return ours;
}

TEST(OsmReaderRealData, OsmiumExportPolygonsAreOurValidFeatures) {
  AVE_REQUIRE_SHARED_FILE(pbf, "data/geo/monaco-latest.osm.pbf");
  if (!ave::test::program_available("osmium")) GTEST_SKIP() << "osmium-tool is not in PATH";
  (void)compare_with_osmium(pbf);
}

// The 2016 extract has 23k cadastre buildings, some of them broken: the repair path on real data.
TEST(OsmReaderRealData, OsmiumExportPolygonsAreOurValidFeaturesOn2016Extract) {
  AVE_REQUIRE_SHARED_FILE(pbf, "data/geo/monaco-osrm-2016.osm.pbf");
  if (!ave::test::program_available("osmium")) GTEST_SKIP() << "osmium-tool is not in PATH";
  const auto ours = compare_with_osmium(pbf);
  const auto repair = ids_of(ours.buildings, true);
  EXPECT_GT(repair.size(), 0U);
  for (const auto& f : ours.buildings) {
    if (!f.needs_repair) continue;
    EXPECT_FALSE(f.repair_reason.empty()) << f.id.to_string();
    ASSERT_FALSE(f.polygons.empty()) << f.id.to_string();
    EXPECT_GE(f.polygons[0].outer.points.size(), 3U) << f.id.to_string();
  }
}

} // namespace
} // namespace ave::world
