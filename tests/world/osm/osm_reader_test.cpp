// The OSM reader on small generated fixtures: what becomes a feature, what is counted and why,
// and that XML and both shapes of Overpass JSON give the same result.
#include "ave/world/osm/osm_reader.hpp"

#include "ave/base/core/error.hpp"
#include "fixture.hpp"
#include "test_support.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <numeric>

namespace ave::world {
namespace {

using ::testing::HasSubstr;

void write_file(const std::filesystem::path& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary);
  out << content;
  ASSERT_TRUE(out.good()) << path;
}

const osm::OsmFeature* find(const std::vector<osm::OsmFeature>& features, model::OsmType type, std::int64_t id) {
  const auto it = std::find_if(features.begin(), features.end(),
                               [&](const osm::OsmFeature& f) { return f.id == model::OsmId{type, id}; });
  return it == features.end() ? nullptr : &*it;
}

std::size_t count(const std::map<std::string, std::size_t>& counts, const std::string& reason) {
  const auto it = counts.find(reason);
  return it == counts.end() ? 0 : it->second;
}

std::size_t total(const std::map<std::string, std::size_t>& counts) {
  return std::accumulate(counts.begin(), counts.end(), std::size_t{0},
                         [](std::size_t sum, const auto& entry) { return sum + entry.second; });
}

// The set of positions of a ring, so that rings can be compared whatever their start point.
std::vector<osm::LonLat> sorted_points(const osm::GeoRing& ring) {
  std::vector<osm::LonLat> points = ring.points;
  std::sort(points.begin(), points.end());
  return points;
}

double ring_area_deg2(const osm::GeoRing& ring) {
  double twice = 0.0;
  for (std::size_t i = 0, j = ring.points.size() - 1; i < ring.points.size(); j = i++)
    twice += ring.points[j].lon_deg * ring.points[i].lat_deg - ring.points[i].lon_deg * ring.points[j].lat_deg;
  return std::abs(twice) / 2.0;
}

class OsmReaderFixture : public ::testing::Test {
protected:
  osm::OsmReadResult read_xml(const osm::OsmReadOptions& options = {}) {
    const auto path = dir_ / "fixture.osm";
    write_file(path, test::reader_fixture().to_osm_xml());
    return osm::read_osm_buildings(path, options);
  }
  ave::test::ScratchDir dir_;
};

TEST_F(OsmReaderFixture, SquareWayBuildingWithTags) {
  const auto result = read_xml();
  const osm::OsmFeature* a = find(result.buildings, model::OsmType::way, 100);
  ASSERT_NE(a, nullptr);
  EXPECT_FALSE(a->is_part);
  EXPECT_FALSE(a->needs_repair);
  EXPECT_EQ(a->tags.at("height"), "10");
  EXPECT_EQ(a->tags.at("name"), "A & B");
  ASSERT_EQ(a->polygons.size(), 1U);
  EXPECT_TRUE(a->polygons[0].holes.empty());
  ASSERT_EQ(a->polygons[0].outer.points.size(), 4U);  // the closing point is not repeated
  const std::vector<osm::LonLat> expected{{7.42, 43.73}, {7.42, 43.731}, {7.421, 43.73}, {7.421, 43.731}};
  const auto got = sorted_points(a->polygons[0].outer);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(got[i].lon_deg, expected[i].lon_deg, 1e-7);
    EXPECT_NEAR(got[i].lat_deg, expected[i].lat_deg, 1e-7);
  }
}

TEST_F(OsmReaderFixture, MultipolygonWithCourtyardHasOneHole) {
  const auto result = read_xml();
  const osm::OsmFeature* r = find(result.buildings, model::OsmType::relation, 200);
  ASSERT_NE(r, nullptr);
  EXPECT_FALSE(r->needs_repair);
  EXPECT_EQ(r->tags.at("building"), "apartments");
  ASSERT_EQ(r->polygons.size(), 1U);
  ASSERT_EQ(r->polygons[0].holes.size(), 1U);
  EXPECT_NEAR(ring_area_deg2(r->polygons[0].outer), 0.002 * 0.002, 1e-12);
  EXPECT_NEAR(ring_area_deg2(r->polygons[0].holes[0]), 0.001 * 0.001, 1e-12);
  // Its untagged member ways are not buildings of their own.
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 201), nullptr);
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 202), nullptr);
}

TEST_F(OsmReaderFixture, BuildingPartIsSeparate) {
  const auto result = read_xml();
  ASSERT_EQ(result.parts.size(), 1U);
  EXPECT_EQ(result.parts[0].id, (model::OsmId{model::OsmType::way, 300}));
  EXPECT_TRUE(result.parts[0].is_part);
  EXPECT_EQ(result.parts[0].tags.at("building:levels"), "3");
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 300), nullptr);
}

TEST_F(OsmReaderFixture, BuildingNoIsIgnored) {
  const auto result = read_xml();
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 400), nullptr);
  EXPECT_EQ(find(result.parts, model::OsmType::way, 400), nullptr);
}

TEST_F(OsmReaderFixture, UnusableWaysAreCountedByReason) {
  const auto result = read_xml();
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 500), nullptr);
  EXPECT_EQ(count(result.skipped, "missing_nodes"), 1U);
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 800), nullptr);
  EXPECT_EQ(count(result.skipped, "too_few_nodes"), 1U);
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 1100), nullptr);
  EXPECT_EQ(count(result.skipped, "invalid_coordinates"), 1U);
  EXPECT_EQ(find(result.buildings, model::OsmType::relation, 1200), nullptr);
  EXPECT_EQ(count(result.skipped, "not_multipolygon_relation"), 1U);
}

TEST_F(OsmReaderFixture, BowTieIsKeptForRepair) {
  const auto result = read_xml();
  const osm::OsmFeature* bow = find(result.buildings, model::OsmType::way, 600);
  ASSERT_NE(bow, nullptr);
  EXPECT_TRUE(bow->needs_repair);
  EXPECT_EQ(bow->repair_reason, "self_intersection");
  ASSERT_EQ(bow->polygons.size(), 1U);
  // The raw ring in the way's node order, for MakeValid.
  const std::vector<osm::LonLat> raw{{7.41, 43.74}, {7.411, 43.741}, {7.411, 43.74}, {7.41, 43.741}};
  ASSERT_EQ(bow->polygons[0].outer.points.size(), raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    EXPECT_NEAR(bow->polygons[0].outer.points[i].lon_deg, raw[i].lon_deg, 1e-7);
    EXPECT_NEAR(bow->polygons[0].outer.points[i].lat_deg, raw[i].lat_deg, 1e-7);
  }
  EXPECT_GE(count(result.assembler_problems, "self_intersection"), 1U);
  EXPECT_EQ(count(result.repaired, "self_intersection"), 2U);  // w600 and r1400
}

TEST_F(OsmReaderFixture, UnclosedWayIsKeptForRepair) {
  const auto result = read_xml();
  const osm::OsmFeature* open = find(result.buildings, model::OsmType::way, 700);
  ASSERT_NE(open, nullptr);
  EXPECT_TRUE(open->needs_repair);
  EXPECT_EQ(open->repair_reason, "unclosed_way");
  EXPECT_EQ(open->polygons.at(0).outer.points.size(), 4U);
  EXPECT_EQ(count(result.repaired, "unclosed_way"), 1U);
}

TEST_F(OsmReaderFixture, TaggedOuterWayIsNotCountedTwice) {
  const auto result = read_xml();
  EXPECT_NE(find(result.buildings, model::OsmType::relation, 900), nullptr);
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 901), nullptr);
  EXPECT_EQ(count(result.skipped, "outer_way_of_relation"), 1U);
  ASSERT_EQ(result.outer_ways_merged.count({model::OsmType::way, 901}), 1U);
  EXPECT_EQ(result.outer_ways_merged.at({model::OsmType::way, 901}), (model::OsmId{model::OsmType::relation, 900}));
}

TEST_F(OsmReaderFixture, RelationRingsAreJoinedFromSeveralWays) {
  const auto result = read_xml();
  const osm::OsmFeature* split = find(result.buildings, model::OsmType::relation, 1300);
  ASSERT_NE(split, nullptr);
  EXPECT_FALSE(split->needs_repair);
  ASSERT_EQ(split->polygons.size(), 1U);
  EXPECT_EQ(split->polygons[0].outer.points.size(), 4U);
  EXPECT_NEAR(ring_area_deg2(split->polygons[0].outer), 0.001 * 0.001, 1e-12);

  // Rejected by osmium: the raw member ways, joined where they share end nodes, for MakeValid.
  const osm::OsmFeature* bow = find(result.buildings, model::OsmType::relation, 1400);
  ASSERT_NE(bow, nullptr);
  EXPECT_TRUE(bow->needs_repair);
  EXPECT_EQ(bow->repair_reason, "self_intersection");
  ASSERT_EQ(bow->polygons.size(), 1U);
  EXPECT_EQ(sorted_points(bow->polygons[0].outer),
            (std::vector<osm::LonLat>{{7.438, 43.738}, {7.438, 43.739}, {7.439, 43.738}, {7.439, 43.739}}));

  EXPECT_EQ(find(result.parts, model::OsmType::relation, 1500), nullptr);
  EXPECT_EQ(count(result.skipped, "missing_member_ways"), 1U);
}

TEST_F(OsmReaderFixture, EveryTaggedObjectIsKeptOrCounted) {
  const auto result = read_xml();
  std::vector<std::string> ids;
  for (const auto& f : result.buildings) ids.push_back(f.id.to_string());
  EXPECT_THAT(ids, ::testing::ElementsAre("w100", "w600", "w700", "w1000", "r200", "r900", "r1300", "r1400"));
  EXPECT_EQ(result.building_objects, 13U);
  EXPECT_EQ(result.part_objects, 2U);
  EXPECT_EQ(result.building_objects + result.part_objects,
            result.buildings.size() + result.parts.size() + total(result.skipped));
  ASSERT_TRUE(result.bounds.has_value());
  EXPECT_NEAR(result.bounds->west_deg, 7.41, 1e-7);
  EXPECT_NEAR(result.bounds->east_deg, 8.001, 1e-7);
  EXPECT_NEAR(result.bounds->north_deg, 44.001, 1e-7);
  EXPECT_GE(result.read_s, 0.0);
  EXPECT_GE(result.assemble_s, 0.0);
}

TEST_F(OsmReaderFixture, BboxKeepsIntersectingFeatures) {
  osm::OsmReadOptions options;
  options.bbox = osm::GeoBounds{7.40, 43.72, 7.45, 43.76};
  const auto result = read_xml(options);
  EXPECT_EQ(find(result.buildings, model::OsmType::way, 1000), nullptr);
  EXPECT_EQ(count(result.skipped, "outside_bbox"), 1U);
  EXPECT_EQ(result.buildings.size(), 7U);
  ASSERT_TRUE(result.bounds.has_value());
  EXPECT_LT(result.bounds->east_deg, 7.45);

  // A box that only touches part of a footprint still keeps it.
  options.bbox = osm::GeoBounds{7.4205, 43.7305, 7.4206, 43.7306};
  const auto inside = read_xml(options);
  ASSERT_EQ(inside.buildings.size(), 1U);
  EXPECT_EQ(inside.buildings[0].id, (model::OsmId{model::OsmType::way, 100}));

  options.bbox = osm::GeoBounds{7.5, 43.0, 7.4, 44.0};  // west > east
  EXPECT_THROW(read_xml(options), base::core::InputError);
}

void expect_same_features(const std::vector<osm::OsmFeature>& a, const std::vector<osm::OsmFeature>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(a[i].id.to_string());
    EXPECT_EQ(a[i].id, b[i].id);
    EXPECT_EQ(a[i].is_part, b[i].is_part);
    EXPECT_EQ(a[i].tags, b[i].tags);
    EXPECT_EQ(a[i].needs_repair, b[i].needs_repair);
    EXPECT_EQ(a[i].repair_reason, b[i].repair_reason);
    ASSERT_EQ(a[i].polygons.size(), b[i].polygons.size());
    for (std::size_t p = 0; p < a[i].polygons.size(); ++p) {
      const auto& pa = a[i].polygons[p];
      const auto& pb = b[i].polygons[p];
      ASSERT_EQ(pa.outer.points.size(), pb.outer.points.size());
      for (std::size_t k = 0; k < pa.outer.points.size(); ++k) {
        EXPECT_NEAR(pa.outer.points[k].lon_deg, pb.outer.points[k].lon_deg, 1e-7);
        EXPECT_NEAR(pa.outer.points[k].lat_deg, pb.outer.points[k].lat_deg, 1e-7);
      }
      EXPECT_EQ(pa.holes.size(), pb.holes.size());
    }
  }
}

TEST_F(OsmReaderFixture, OverpassJsonGivesTheSameFeatures) {
  const auto xml = read_xml();
  for (const auto& [name, text] : {std::pair{"body_skel.json", test::reader_fixture().to_overpass_body_skel()},
                                   std::pair{"geom.json", test::reader_fixture().to_overpass_geom()}}) {
    SCOPED_TRACE(name);
    const auto path = dir_ / name;
    write_file(path, text);
    const auto json = osm::read_osm_buildings(path);
    expect_same_features(xml.buildings, json.buildings);
    expect_same_features(xml.parts, json.parts);
    EXPECT_EQ(xml.skipped, json.skipped);
    EXPECT_EQ(xml.repaired, json.repaired);
    EXPECT_EQ(xml.building_objects, json.building_objects);
    EXPECT_EQ(xml.part_objects, json.part_objects);
  }
}

TEST_F(OsmReaderFixture, FormatComesFromContent) {
  // Overpass JSON saved under a name without .json, and XML under .xml.
  const auto json_path = dir_ / "response.txt";
  write_file(json_path, test::reader_fixture().to_overpass_body_skel());
  EXPECT_EQ(osm::read_osm_buildings(json_path).buildings.size(), 8U);
  const auto xml_path = dir_ / "export.xml";
  write_file(xml_path, test::reader_fixture().to_osm_xml());
  EXPECT_EQ(osm::read_osm_buildings(xml_path).buildings.size(), 8U);
  // Compressed XML, by content whatever the name says.
  for (const std::string program : {"gzip", "bzip2"}) {
    if (!ave::test::program_available(program)) continue;
    const auto copy = dir_ / (program + ".osm");
    write_file(copy, test::reader_fixture().to_osm_xml());
    ASSERT_EQ(ave::test::run_process({program, "-k", copy.string()}).exit_code, 0);
    const auto compressed = dir_ / (program + ".osm" + (program == "gzip" ? ".gz" : ".bz2"));
    EXPECT_EQ(osm::read_osm_buildings(compressed).buildings.size(), 8U) << program;
    const auto renamed = dir_ / (program + ".data");
    std::filesystem::rename(compressed, renamed);
    EXPECT_EQ(osm::read_osm_buildings(renamed).buildings.size(), 8U) << program;
  }
}

TEST_F(OsmReaderFixture, MalformedJsonElementsAreCounted) {
  const auto path = dir_ / "odd.json";
  write_file(path, R"({"elements": [
    {"type": "node", "id": 1, "lat": 43.73, "lon": 7.42},
    {"type": "node", "id": 2, "lat": 43.73, "lon": 7.421},
    {"type": "node", "id": 3, "lat": 43.731, "lon": 7.421},
    {"type": "way", "nodes": [1, 2, 3, 1], "tags": {"building": "yes"}},
    {"type": "way", "id": 7, "nodes": [1, 2, 3, 1], "tags": {"building": "yes"}},
    {"type": "count", "id": 0, "tags": {"total": "5"}},
    42
  ]})");
  const auto result = osm::read_osm_buildings(path);
  ASSERT_EQ(result.buildings.size(), 1U);
  EXPECT_EQ(result.buildings[0].id, (model::OsmId{model::OsmType::way, 7}));
  EXPECT_EQ(count(result.skipped, "malformed_element"), 3U);
}

void expect_input_error(const std::filesystem::path& path, const std::string& message_part) {
  try {
    (void)osm::read_osm_buildings(path);
    ADD_FAILURE() << "no InputError for " << path;
  } catch (const base::core::InputError& e) {
    EXPECT_EQ(e.input(), path.string());
    EXPECT_THAT(e.what(), HasSubstr(path.string()));
    EXPECT_THAT(e.what(), HasSubstr(message_part));
  }
}

TEST_F(OsmReaderFixture, MissingAndEmptyFilesAreInputErrors) {
  expect_input_error(dir_ / "absent.osm.pbf", "no such file");
  write_file(dir_ / "empty.osm", "");
  expect_input_error(dir_ / "empty.osm", "empty file");
}

TEST_F(OsmReaderFixture, GarbageXmlIsAnInputError) {
  write_file(dir_ / "garbage.osm", "this is not XML at all\n");
  expect_input_error(dir_ / "garbage.osm", "cannot read OSM data");
  // Well-formed start, then cut off in the middle of the file.
  const std::string xml = test::reader_fixture().to_osm_xml();
  write_file(dir_ / "cut.osm", xml.substr(0, xml.size() / 2));
  expect_input_error(dir_ / "cut.osm", "XML");
  write_file(dir_ / "mismatch.osm", "<osm version=\"0.6\"><node id=\"1\" lat=\"1\" lon=\"1\"></osm>");
  expect_input_error(dir_ / "mismatch.osm", "mismatched tag");
}

TEST_F(OsmReaderFixture, InvalidJsonIsAnInputError) {
  const std::string json = test::reader_fixture().to_overpass_body_skel();
  write_file(dir_ / "cut.json", json.substr(0, json.size() / 2));
  expect_input_error(dir_ / "cut.json", "invalid JSON");
  write_file(dir_ / "array.json", "{\"version\": 0.6}");
  expect_input_error(dir_ / "array.json", "elements");
  write_file(dir_ / "timeout.json",
             R"({"elements": [], "remark": "runtime error: Query timed out in \"query\" at line 3 after 26 seconds."})");
  expect_input_error(dir_ / "timeout.json", "incomplete");
}

TEST(OsmReaderRealData, TruncatedPbfIsAnInputError) {
  AVE_REQUIRE_SHARED_FILE(pbf, "data/geo/monaco-latest.osm.pbf");
  ave::test::ScratchDir dir;
  std::ifstream in(pbf, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000U);
  const auto path = dir / "half.osm.pbf";
  write_file(path, bytes.substr(0, bytes.size() / 2));
  expect_input_error(path, "cannot read OSM data");
}

TEST(OverpassQuery, SelectsBuildingsAndPartsInTheBox) {
  const std::string q = osm::overpass_query_for_buildings(osm::GeoBounds{7.409, 43.723, 7.44, 43.752}, 90);
  EXPECT_THAT(q, HasSubstr("[out:json][timeout:90];"));
  EXPECT_THAT(q, HasSubstr("way[\"building\"](43.7230000,7.4090000,43.7520000,7.4400000);"));
  EXPECT_THAT(q, HasSubstr("relation[\"building\"](43.7230000,7.4090000,43.7520000,7.4400000);"));
  EXPECT_THAT(q, HasSubstr("way[\"building:part\"]("));
  EXPECT_THAT(q, HasSubstr("relation[\"building:part\"]("));
  EXPECT_THAT(q, HasSubstr("out body;\n>;\nout skel qt;"));
  EXPECT_THROW((void)osm::overpass_query_for_buildings(osm::GeoBounds{7.5, 43.0, 7.4, 44.0}), std::invalid_argument);
  EXPECT_THROW((void)osm::overpass_query_for_buildings(osm::GeoBounds{7.4, 43.0, 7.5, 44.0}, 0), std::invalid_argument);
}

TEST(GeoBoundsTest, ValidityAndIntersection) {
  EXPECT_TRUE((osm::GeoBounds{7.4, 43.7, 7.5, 43.8}.valid()));
  EXPECT_FALSE((osm::GeoBounds{7.4, 43.7, 7.5, 93.0}.valid()));
  EXPECT_FALSE((osm::GeoBounds{7.4, 43.7, std::numeric_limits<double>::quiet_NaN(), 43.8}.valid()));
  const osm::GeoBounds a{0, 0, 1, 1};
  EXPECT_TRUE(a.intersects({1, 1, 2, 2}));  // touching corners
  EXPECT_TRUE(a.intersects({0.2, 0.2, 0.3, 0.3}));
  EXPECT_FALSE(a.intersects({1.1, 0, 2, 1}));
  EXPECT_FALSE(a.intersects({0, -2, 1, -0.1}));
}

} // namespace
} // namespace ave::world
