#include "fixture.hpp"

#include <fmt/format.h>

#include <set>

namespace ave::world::test {
namespace {

using json = nlohmann::json;

std::string xml_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

void xml_tags(std::string& out, const std::map<std::string, std::string>& tags) {
  for (const auto& [k, v] : tags) out += fmt::format("    <tag k=\"{}\" v=\"{}\"/>\n", xml_escape(k), xml_escape(v));
}

json json_tags(const std::map<std::string, std::string>& tags) {
  json t = json::object();
  for (const auto& [k, v] : tags) t[k] = v;
  return t;
}

json geometry_of(const Fixture& f, const FixtureWay& way) {
  json g = json::array();
  for (const auto id : way.nodes) {
    const FixtureNode* n = f.node(id);
    g.push_back(n != nullptr ? json{{"lat", n->lat_deg}, {"lon", n->lon_deg}} : json(nullptr));
  }
  return g;
}

} // namespace

std::string Fixture::to_osm_xml() const {
  std::string out = "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\" generator=\"ave-test\">\n";
  for (const auto& n : nodes)
    out += fmt::format("  <node id=\"{}\" version=\"1\" lat=\"{:.7f}\" lon=\"{:.7f}\"/>\n", n.id, n.lat_deg, n.lon_deg);
  for (const auto& w : ways) {
    out += fmt::format("  <way id=\"{}\" version=\"1\">\n", w.id);
    for (const auto id : w.nodes) out += fmt::format("    <nd ref=\"{}\"/>\n", id);
    xml_tags(out, w.tags);
    out += "  </way>\n";
  }
  for (const auto& r : relations) {
    out += fmt::format("  <relation id=\"{}\" version=\"1\">\n", r.id);
    for (const auto& m : r.members)
      out += fmt::format("    <member type=\"{}\" ref=\"{}\" role=\"{}\"/>\n", m.type, m.ref, m.role);
    xml_tags(out, r.tags);
    out += "  </relation>\n";
  }
  return out + "</osm>\n";
}

std::string Fixture::to_overpass_body_skel() const {
  json elements = json::array();
  // out body: the tagged ways and relations ...
  for (const auto& w : ways) {
    if (w.tags.empty()) continue;
    elements.push_back({{"type", "way"}, {"id", w.id}, {"nodes", w.nodes}, {"tags", json_tags(w.tags)}});
  }
  for (const auto& r : relations) {
    json members = json::array();
    for (const auto& m : r.members) members.push_back({{"type", m.type}, {"ref", m.ref}, {"role", m.role}});
    elements.push_back({{"type", "relation"}, {"id", r.id}, {"members", members}, {"tags", json_tags(r.tags)}});
  }
  // ... then `>; out skel qt;`: every member way again without tags (Overpass repeats the tagged
  // ones too), then the nodes.
  for (const auto& r : relations) {
    for (const auto& m : r.members) {
      if (m.type != "way") continue;
      if (const FixtureWay* w = way(m.ref)) elements.push_back({{"type", "way"}, {"id", w->id}, {"nodes", w->nodes}});
    }
  }
  for (const auto& n : nodes) elements.push_back({{"type", "node"}, {"id", n.id}, {"lat", n.lat_deg}, {"lon", n.lon_deg}});
  return json{{"version", 0.6}, {"generator", "ave-test"}, {"elements", elements}}.dump(1);
}

std::string Fixture::to_overpass_geom() const {
  json elements = json::array();
  for (const auto& w : ways) {
    if (w.tags.empty()) continue;
    elements.push_back({{"type", "way"},
                        {"id", w.id},
                        {"nodes", w.nodes},
                        {"geometry", geometry_of(*this, w)},
                        {"tags", json_tags(w.tags)}});
  }
  for (const auto& r : relations) {
    json members = json::array();
    for (const auto& m : r.members) {
      json member{{"type", m.type}, {"ref", m.ref}, {"role", m.role}};
      if (const FixtureWay* w = m.type == "way" ? way(m.ref) : nullptr) member["geometry"] = geometry_of(*this, *w);
      members.push_back(member);
    }
    elements.push_back({{"type", "relation"}, {"id", r.id}, {"members", members}, {"tags", json_tags(r.tags)}});
  }
  return json{{"version", 0.6}, {"generator", "ave-test"}, {"elements", elements}}.dump();
}

void add_square(Fixture& f, std::int64_t first_id, double lon_deg, double lat_deg, double size_deg) {
  f.nodes.push_back({first_id, lon_deg, lat_deg});
  f.nodes.push_back({first_id + 1, lon_deg + size_deg, lat_deg});
  f.nodes.push_back({first_id + 2, lon_deg + size_deg, lat_deg + size_deg});
  f.nodes.push_back({first_id + 3, lon_deg, lat_deg + size_deg});
}

Fixture reader_fixture() {
  Fixture f;
  const auto square_way = [&](std::int64_t way_id, std::int64_t first_node, double lon, double lat, double size,
                              std::map<std::string, std::string> tags) {
    add_square(f, first_node, lon, lat, size);
    f.ways.push_back({way_id, {first_node, first_node + 1, first_node + 2, first_node + 3, first_node}, std::move(tags)});
  };
  // w100: a plain building.
  square_way(100, 1, 7.4200, 43.7300, 0.0010, {{"building", "yes"}, {"height", "10"}, {"name", "A & B"}});
  // r200: a multipolygon building with a courtyard; its ways are untagged.
  square_way(201, 11, 7.4300, 43.7300, 0.0020, {});
  square_way(202, 15, 7.4305, 43.7305, 0.0010, {});
  f.relations.push_back({200,
                         {{"way", 201, "outer"}, {"way", 202, "inner"}},
                         {{"type", "multipolygon"}, {"building", "apartments"}, {"building:levels", "6"}}});
  // w300: a building:part.
  square_way(300, 21, 7.4250, 43.7350, 0.0005, {{"building:part", "yes"}, {"building:levels", "3"}});
  // w400: building=no, not a building.
  square_way(400, 31, 7.4260, 43.7360, 0.0005, {{"building", "no"}, {"amenity", "parking"}});
  // w500: node 49 is not in the file.
  add_square(f, 41, 7.4270, 43.7370, 0.0005);
  f.ways.push_back({500, {41, 42, 49, 44, 41}, {{"building", "yes"}}});
  // w600: a bow tie (the ring crosses itself).
  f.nodes.push_back({51, 7.4100, 43.7400});
  f.nodes.push_back({52, 7.4110, 43.7410});
  f.nodes.push_back({53, 7.4110, 43.7400});
  f.nodes.push_back({54, 7.4100, 43.7410});
  f.ways.push_back({600, {51, 52, 53, 54, 51}, {{"building", "yes"}}});
  // w700: a building way that is not closed.
  add_square(f, 61, 7.4150, 43.7450, 0.0005);
  f.ways.push_back({700, {61, 62, 63, 64}, {{"building", "garage"}}});
  // w800: closed but only two distinct positions.
  f.nodes.push_back({71, 7.4160, 43.7460});
  f.nodes.push_back({72, 7.4161, 43.7461});
  f.ways.push_back({800, {71, 72, 71}, {{"building", "yes"}}});
  // r900 with outer way w901, both tagged building: one building, not two.
  square_way(901, 81, 7.4180, 43.7480, 0.0008, {{"building", "yes"}, {"building:levels", "2"}});
  f.relations.push_back({900, {{"way", 901, "outer"}}, {{"type", "multipolygon"}, {"building", "yes"}}});
  // w1000: a building far from Monaco, for the bbox test.
  square_way(1000, 91, 8.0000, 44.0000, 0.0010, {{"building", "yes"}});
  // w1100: one node with latitude 95.
  add_square(f, 101, 7.4190, 43.7490, 0.0005);
  f.nodes.back().lat_deg = 95.0;
  f.ways.push_back({1100, {101, 102, 103, 104, 101}, {{"building", "yes"}}});
  // r1200: type=building groups an outline and parts; it is no area itself.
  f.relations.push_back({1200, {{"way", 100, "outline"}, {"way", 300, "part"}}, {{"type", "building"}, {"building", "yes"}}});
  // r1300: one ring split over two outer ways (one of them reversed): osmium joins them.
  add_square(f, 111, 7.4350, 43.7350, 0.0010);
  f.ways.push_back({1301, {111, 112, 113}, {}});
  f.ways.push_back({1302, {111, 114, 113}, {}});
  f.relations.push_back({1300, {{"way", 1301, "outer"}, {"way", 1302, "outer"}}, {{"type", "multipolygon"}, {"building", "yes"}}});
  // r1400: a bow tie split over two outer ways: rejected by osmium, kept with the ways joined.
  f.nodes.push_back({121, 7.4380, 43.7380});
  f.nodes.push_back({122, 7.4390, 43.7390});
  f.nodes.push_back({123, 7.4390, 43.7380});
  f.nodes.push_back({124, 7.4380, 43.7390});
  f.ways.push_back({1401, {121, 122, 123}, {}});
  f.ways.push_back({1402, {123, 124, 121}, {}});
  f.relations.push_back({1400, {{"way", 1401, "outer"}, {"way", 1402, ""}}, {{"type", "multipolygon"}, {"building", "yes"}}});
  // r1500: its member way 9999 is not in the file (cut off by an extract's boundary).
  f.relations.push_back({1500, {{"way", 1301, "outer"}, {"way", 9999, "outer"}}, {{"type", "multipolygon"}, {"building:part", "yes"}}});
  return f;
}

} // namespace ave::world::test
