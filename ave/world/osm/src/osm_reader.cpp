#include "ave/world/osm/osm_reader.hpp"

#include "osmium_includes.hpp"
#include "overpass_json.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/regular_file.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <utility>

namespace ave::world::osm {

bool GeoBounds::valid() const {
  const std::array<double, 4> values{west_deg, south_deg, east_deg, north_deg};
  if (!std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); })) return false;
  return west_deg >= -180.0 && east_deg <= 180.0 && south_deg >= -90.0 && north_deg <= 90.0 &&
         west_deg <= east_deg && south_deg <= north_deg;
}

bool GeoBounds::intersects(const GeoBounds& other) const {
  return west_deg <= other.east_deg && other.west_deg <= east_deg && south_deg <= other.north_deg &&
         other.south_deg <= north_deg;
}

void GeoBounds::extend(const LonLat& p) {
  west_deg = std::min(west_deg, p.lon_deg);
  east_deg = std::max(east_deg, p.lon_deg);
  south_deg = std::min(south_deg, p.lat_deg);
  north_deg = std::max(north_deg, p.lat_deg);
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Which feature lists an object belongs in. An object tagged both building and building:part is
// both a building outline and a part volume (Simple 3D Buildings), so it goes in both.
struct Kinds {
  bool building = false;
  bool part = false;
  bool any() const { return building || part; }
};

Kinds classify(const osmium::TagList& tags) {
  const char* building = tags.get_value_by_key("building");
  const char* part = tags.get_value_by_key("building:part");
  return {building != nullptr && std::strcmp(building, "no") != 0, part != nullptr && std::strcmp(part, "no") != 0};
}

model::Tags to_tags(const osmium::TagList& tags) {
  model::Tags out;
  for (const auto& tag : tags) out.emplace(tag.key(), tag.value());
  return out;
}

// A way's node with the location the index gave it (undefined when the node is not in the file).
struct RawNode {
  osmium::object_id_type ref = 0;
  osmium::Location location;
};
using RawNodes = std::vector<RawNode>;

RawNodes raw_nodes(const osmium::Way& way) {
  RawNodes out;
  out.reserve(way.nodes().size());
  for (const auto& node_ref : way.nodes()) out.push_back({node_ref.ref(), node_ref.location()});
  return out;
}

struct WayRecord {
  osmium::object_id_type id = 0;
  Kinds kinds;
  model::Tags tags;
  RawNodes nodes;
};

struct RelationMemberWay {
  osmium::object_id_type way_id = 0;
  bool inner = false;  // role "inner"; any other role (outer, empty, wrong) counts as outer
};

struct RelationRecord {
  osmium::object_id_type id = 0;
  Kinds kinds;
  model::Tags tags;
  std::vector<RelationMemberWay> ways;
};

// What osmium's assembler made of one way or relation.
struct AssembledArea {
  bool empty = true;  // the assembler failed (osmium writes an area without rings then)
  std::vector<GeoPolygon> polygons;
};

using ObjectKey = std::pair<osmium::item_type, osmium::object_id_type>;

// Counts osmium's problem reports by type and remembers the first problem of each object, which
// becomes the repair reason when the object is kept with its raw rings.
class ProblemCounter : public osmium::area::ProblemReporter {
public:
  const std::map<std::string, std::size_t>& counts() const { return counts_; }
  std::string first_problem(osmium::item_type type, osmium::object_id_type id) const {
    const auto it = first_.find({type, id});
    return it == first_.end() ? std::string() : it->second;
  }

  void report_duplicate_node(osmium::object_id_type, osmium::object_id_type, osmium::Location) override {
    add("duplicate_node");
  }
  void report_touching_ring(osmium::object_id_type, osmium::Location) override { add("touching_ring"); }
  void report_intersection(osmium::object_id_type, osmium::Location, osmium::Location, osmium::object_id_type,
                           osmium::Location, osmium::Location, osmium::Location) override {
    add("self_intersection");
  }
  void report_duplicate_segment(const osmium::NodeRef&, const osmium::NodeRef&) override { add("duplicate_segment"); }
  void report_overlapping_segment(const osmium::NodeRef&, const osmium::NodeRef&) override {
    add("overlapping_segment");
  }
  void report_ring_not_closed(const osmium::NodeRef&, const osmium::Way*) override { add("ring_not_closed"); }
  void report_role_should_be_outer(osmium::object_id_type, osmium::Location, osmium::Location) override {
    add("role_should_be_outer");
  }
  void report_role_should_be_inner(osmium::object_id_type, osmium::Location, osmium::Location) override {
    add("role_should_be_inner");
  }
  void report_way_in_multiple_rings(const osmium::Way&) override { add("way_in_multiple_rings"); }
  void report_inner_with_same_tags(const osmium::Way&) override { add("inner_with_same_tags"); }
  void report_invalid_location(osmium::object_id_type, osmium::object_id_type) override { add("invalid_location"); }
  void report_duplicate_way(const osmium::Way&) override { add("duplicate_way"); }

private:
  void add(const char* problem) {
    ++counts_[problem];
    first_.try_emplace({m_object_type, m_object_id}, problem);
  }

  std::map<std::string, std::size_t> counts_;
  std::map<ObjectKey, std::string> first_;
};

// Forwards to the multipolygon manager's second-pass handler and clocks it: the manager assembles
// areas inside way() (closed ways, and relations completed by their last member way).
template <typename THandler>
class TimedHandler : public osmium::handler::Handler {
public:
  TimedHandler(THandler& inner, double& seconds) : inner_(inner), seconds_(seconds) {}
  void node(const osmium::Node& node) { inner_.node(node); }
  void way(const osmium::Way& way) {
    const auto start = Clock::now();
    inner_.way(way);
    seconds_ += seconds_since(start);
  }
  void flush() {
    const auto start = Clock::now();
    inner_.flush();
    seconds_ += seconds_since(start);
  }

private:
  THandler& inner_;
  double& seconds_;
};

using Manager = osmium::area::MultipolygonManager<osmium::area::Assembler>;

// Everything the two passes collect; turned into features afterwards.
struct Collected {
  std::vector<RelationRecord> relations;            // building/part multipolygon relations
  std::unordered_set<osmium::object_id_type> member_way_ids;  // ways of those relations
  // way id -> relations (index into `relations`) that have it as an outer member
  std::unordered_map<osmium::object_id_type, std::vector<std::size_t>> outer_member_of;
  std::vector<WayRecord> ways;                                      // tagged building/part ways
  std::unordered_map<osmium::object_id_type, RawNodes> member_ways;  // found member ways
  std::map<ObjectKey, AssembledArea> areas;
  std::size_t building_objects = 0;
  std::size_t part_objects = 0;
  std::map<std::string, std::size_t> skipped;

  void count_objects(Kinds kinds) {
    building_objects += kinds.building ? 1U : 0U;
    part_objects += kinds.part ? 1U : 0U;
  }
  void skip(Kinds kinds, const std::string& reason) {
    skipped[reason] += (kinds.building ? 1U : 0U) + (kinds.part ? 1U : 0U);
  }
};

class FirstPassHandler : public osmium::handler::Handler {
public:
  FirstPassHandler(Collected& collected, Manager& manager) : collected_(collected), manager_(manager) {}

  void relation(const osmium::Relation& relation) {
    manager_.relation(relation);
    const Kinds kinds = classify(relation.tags());
    if (!kinds.any()) return;
    collected_.count_objects(kinds);
    const char* type = relation.tags().get_value_by_key("type");
    if (type == nullptr || std::strcmp(type, "multipolygon") != 0) {
      // type=building relations group outline and parts; their members carry the geometry.
      collected_.skip(kinds, "not_multipolygon_relation");
      spdlog::debug("r{}: tagged building but type={}, not a multipolygon", relation.id(), type ? type : "(none)");
      return;
    }
    RelationRecord record{relation.id(), kinds, to_tags(relation.tags()), {}};
    const std::size_t index = collected_.relations.size();
    for (const auto& member : relation.members()) {
      if (member.type() != osmium::item_type::way) continue;
      const bool inner = std::strcmp(member.role(), "inner") == 0;
      record.ways.push_back({member.ref(), inner});
      collected_.member_way_ids.insert(member.ref());
      if (!inner) collected_.outer_member_of[member.ref()].push_back(index);
    }
    collected_.relations.push_back(std::move(record));
  }

private:
  Collected& collected_;
  Manager& manager_;
};

class SecondPassHandler : public osmium::handler::Handler {
public:
  explicit SecondPassHandler(Collected& collected) : collected_(collected) {}

  void way(const osmium::Way& way) {
    if (collected_.member_way_ids.count(way.id()) != 0) collected_.member_ways[way.id()] = raw_nodes(way);
    const Kinds kinds = classify(way.tags());
    if (!kinds.any()) return;
    collected_.count_objects(kinds);
    collected_.ways.push_back({way.id(), kinds, to_tags(way.tags()), raw_nodes(way)});
  }

private:
  Collected& collected_;
};

LonLat to_lonlat(const osmium::Location& location) { return {location.lon_without_check(), location.lat_without_check()}; }

// A ring without its closing point and without consecutive duplicates.
template <typename TLocations>
GeoRing make_ring(const TLocations& locations) {
  GeoRing ring;
  for (const osmium::Location& location : locations) {
    const LonLat p = to_lonlat(location);
    if (ring.points.empty() || ring.points.back() != p) ring.points.push_back(p);
  }
  if (ring.points.size() > 1 && ring.points.front() == ring.points.back()) ring.points.pop_back();
  return ring;
}

std::vector<osmium::Location> locations_of(const osmium::NodeRefList& refs) {
  std::vector<osmium::Location> out;
  out.reserve(refs.size());
  for (const auto& ref : refs) out.push_back(ref.location());
  return out;
}

void collect_areas(const osmium::memory::Buffer& buffer, std::map<ObjectKey, AssembledArea>& areas) {
  for (const auto& area : buffer.select<osmium::Area>()) {
    AssembledArea assembled;
    for (const auto& outer : area.outer_rings()) {
      GeoPolygon polygon;
      polygon.outer = make_ring(locations_of(outer));
      for (const auto& inner : area.inner_rings(outer)) polygon.holes.push_back(make_ring(locations_of(inner)));
      assembled.polygons.push_back(std::move(polygon));
    }
    assembled.empty = assembled.polygons.empty();
    const auto type = area.from_way() ? osmium::item_type::way : osmium::item_type::relation;
    areas[{type, area.orig_id()}] = std::move(assembled);
  }
}

// Why a list of node positions cannot make a ring, or empty when it can.
std::string unusable_reason(const RawNodes& nodes) {
  for (const auto& node : nodes) {
    if (node.location.is_undefined()) return "missing_nodes";
  }
  for (const auto& node : nodes) {
    if (!node.location.valid()) return "invalid_coordinates";
  }
  return {};
}

std::size_t distinct_positions(const RawNodes& nodes) {
  std::set<std::pair<std::int32_t, std::int32_t>> positions;
  for (const auto& node : nodes) positions.emplace(node.location.x(), node.location.y());
  return positions.size();
}

std::vector<osmium::Location> node_locations(const RawNodes& nodes) {
  std::vector<osmium::Location> out;
  out.reserve(nodes.size());
  for (const auto& node : nodes) out.push_back(node.location);
  return out;
}

// Joins member ways into rings end to end (reversing a way where needed), the way a person reads
// a broken multipolygon; chains that never close become rings anyway for MakeValid to close.
std::vector<GeoRing> join_rings(std::vector<std::vector<osmium::Location>> pieces) {
  std::vector<GeoRing> rings;
  pieces.erase(std::remove_if(pieces.begin(), pieces.end(), [](const auto& p) { return p.empty(); }), pieces.end());
  while (!pieces.empty()) {
    std::vector<osmium::Location> chain = std::move(pieces.back());
    pieces.pop_back();
    bool extended = true;
    while (extended && chain.front() != chain.back()) {
      extended = false;
      for (auto it = pieces.begin(); it != pieces.end(); ++it) {
        auto& piece = *it;
        if (piece.front() == chain.back()) {
          chain.insert(chain.end(), piece.begin() + 1, piece.end());
        } else if (piece.back() == chain.back()) {
          chain.insert(chain.end(), piece.rbegin() + 1, piece.rend());
        } else if (piece.back() == chain.front()) {
          chain.insert(chain.begin(), piece.begin(), piece.end() - 1);
        } else if (piece.front() == chain.front()) {
          chain.insert(chain.begin(), piece.rbegin(), piece.rend() - 1);
        } else {
          continue;
        }
        pieces.erase(it);
        extended = true;
        break;
      }
    }
    GeoRing ring = make_ring(chain);
    if (ring.points.size() >= 3) rings.push_back(std::move(ring));
  }
  return rings;
}

bool point_in_ring(const LonLat& p, const GeoRing& ring) {
  bool inside = false;
  const auto& pts = ring.points;
  for (std::size_t i = 0, j = pts.size() - 1; i < pts.size(); j = i++) {
    if ((pts[i].lat_deg > p.lat_deg) != (pts[j].lat_deg > p.lat_deg) &&
        p.lon_deg < (pts[j].lon_deg - pts[i].lon_deg) * (p.lat_deg - pts[i].lat_deg) / (pts[j].lat_deg - pts[i].lat_deg) +
                        pts[i].lon_deg)
      inside = !inside;
  }
  return inside;
}

GeoBounds feature_bounds(const OsmFeature& feature) {
  const LonLat& first = feature.polygons.front().outer.points.front();
  GeoBounds bounds{first.lon_deg, first.lat_deg, first.lon_deg, first.lat_deg};
  for (const auto& polygon : feature.polygons) {
    for (const auto& p : polygon.outer.points) bounds.extend(p);
  }
  return bounds;
}

class FeatureBuilder {
public:
  FeatureBuilder(Collected& collected, const ProblemCounter& problems, OsmReadResult& result,
                 const OsmReadOptions& options)
      : collected_(collected), problems_(problems), result_(result), options_(options) {}

  void build() {
    std::vector<bool> relation_kept_building(collected_.relations.size(), false);
    std::vector<bool> relation_kept_part(collected_.relations.size(), false);
    for (std::size_t i = 0; i < collected_.relations.size(); ++i) {
      const auto& relation = collected_.relations[i];
      if (build_relation(relation)) {
        relation_kept_building[i] = relation.kinds.building;
        relation_kept_part[i] = relation.kinds.part;
      }
    }
    for (const auto& way : collected_.ways) {
      Kinds remaining = way.kinds;
      // A tagged outer way of a multipolygon of the same kind is the same footprint as the
      // relation (old-style tagging, or tags on both); counting both would build it twice.
      if (const auto it = collected_.outer_member_of.find(way.id); it != collected_.outer_member_of.end()) {
        for (const std::size_t index : it->second) {
          const model::OsmId relation_id{model::OsmType::relation, collected_.relations[index].id};
          if (remaining.building && relation_kept_building[index]) {
            remaining.building = false;
            collected_.skip({true, false}, "outer_way_of_relation");
            result_.outer_ways_merged[{model::OsmType::way, way.id}] = relation_id;
          }
          if (remaining.part && relation_kept_part[index]) {
            remaining.part = false;
            collected_.skip({false, true}, "outer_way_of_relation");
            result_.outer_ways_merged[{model::OsmType::way, way.id}] = relation_id;
          }
        }
      }
      if (remaining.any()) build_way(way, remaining);
    }
  }

private:
  bool build_relation(const RelationRecord& relation) {
    const model::OsmId id{model::OsmType::relation, relation.id};
    if (relation.ways.empty()) return skip(relation.kinds, id, "no_outer_ring");
    std::vector<std::vector<osmium::Location>> outer_pieces;
    std::vector<std::vector<osmium::Location>> inner_pieces;
    for (const auto& member : relation.ways) {
      const auto it = collected_.member_ways.find(member.way_id);
      if (it == collected_.member_ways.end()) return skip(relation.kinds, id, "missing_member_ways");
      if (const auto reason = unusable_reason(it->second); !reason.empty()) return skip(relation.kinds, id, reason);
      (member.inner ? inner_pieces : outer_pieces).push_back(node_locations(it->second));
    }
    OsmFeature feature;
    feature.id = id;
    feature.tags = relation.tags;
    const auto area = collected_.areas.find({osmium::item_type::relation, relation.id});
    if (area != collected_.areas.end() && !area->second.empty) {
      feature.polygons = area->second.polygons;
    } else {
      const auto fallback_start = Clock::now();
      std::vector<GeoRing> outers = join_rings(std::move(outer_pieces));
      std::vector<GeoRing> inners = join_rings(std::move(inner_pieces));
      if (outers.empty()) return skip(relation.kinds, id, "no_outer_ring");
      for (auto& outer : outers) feature.polygons.push_back({std::move(outer), {}});
      for (auto& inner : inners) {
        // The outer ring around the hole's first point takes it; MakeValid sorts out the rest.
        auto owner = std::find_if(feature.polygons.begin(), feature.polygons.end(), [&](const GeoPolygon& polygon) {
          return point_in_ring(inner.points.front(), polygon.outer);
        });
        if (owner == feature.polygons.end()) owner = feature.polygons.begin();
        owner->holes.push_back(std::move(inner));
      }
      feature.needs_repair = true;
      feature.repair_reason = problems_.first_problem(osmium::item_type::relation, relation.id);
      if (feature.repair_reason.empty()) feature.repair_reason = "not_assembled";
      result_.assemble_s += seconds_since(fallback_start);
    }
    return keep(std::move(feature), relation.kinds);
  }

  void build_way(const WayRecord& way, Kinds kinds) {
    const model::OsmId id{model::OsmType::way, way.id};
    if (const auto reason = unusable_reason(way.nodes); !reason.empty()) {
      skip(kinds, id, reason);
      return;
    }
    if (distinct_positions(way.nodes) < 3) {
      skip(kinds, id, "too_few_nodes");
      return;
    }
    OsmFeature feature;
    feature.id = id;
    feature.tags = way.tags;
    const auto area = collected_.areas.find({osmium::item_type::way, way.id});
    if (area != collected_.areas.end() && !area->second.empty) {
      feature.polygons = area->second.polygons;
    } else {
      feature.polygons.push_back({make_ring(node_locations(way.nodes)), {}});
      feature.needs_repair = true;
      const bool closed = way.nodes.front().location == way.nodes.back().location;
      feature.repair_reason = closed ? problems_.first_problem(osmium::item_type::way, way.id) : "unclosed_way";
      if (feature.repair_reason.empty()) feature.repair_reason = "not_assembled";
    }
    keep(std::move(feature), kinds);
  }

  bool skip(Kinds kinds, const model::OsmId& id, const std::string& reason) {
    collected_.skip(kinds, reason);
    spdlog::debug("{}: skipped: {}", id.to_string(), reason);
    return false;
  }

  bool keep(OsmFeature feature, Kinds kinds) {
    const GeoBounds bounds = feature_bounds(feature);
    if (options_.bbox && !options_.bbox->intersects(bounds)) return skip(kinds, feature.id, "outside_bbox");
    if (!result_.bounds) {
      result_.bounds = bounds;
    } else {
      result_.bounds->extend({bounds.west_deg, bounds.south_deg});
      result_.bounds->extend({bounds.east_deg, bounds.north_deg});
    }
    if (feature.needs_repair) {
      result_.repaired[feature.repair_reason] += (kinds.building ? 1U : 0U) + (kinds.part ? 1U : 0U);
      spdlog::debug("{}: kept for repair: {}", feature.id.to_string(), feature.repair_reason);
    }
    if (kinds.building && kinds.part) {
      OsmFeature part = feature;
      part.is_part = true;
      result_.parts.push_back(std::move(part));
    } else if (kinds.part) {
      feature.is_part = true;
      result_.parts.push_back(std::move(feature));
      return true;
    }
    result_.buildings.push_back(std::move(feature));
    return true;
  }

  Collected& collected_;
  const ProblemCounter& problems_;
  OsmReadResult& result_;
  const OsmReadOptions& options_;
};

// Where the data comes from: an osmium-readable file (with the format osmium should use) or
// Overpass JSON.
struct Source {
  bool json = false;
  std::string osmium_format;  // empty: let osmium decide from the file name
};

Source detect_format(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw base::core::InputError(file.string(), "cannot open file");
  std::array<char, 64> head{};
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  const auto n = static_cast<std::size_t>(in.gcount());
  if (n == 0) throw base::core::InputError(file.string(), "empty file");
  const auto byte = [&](std::size_t i) { return i < n ? static_cast<unsigned char>(head[i]) : 0U; };
  // Content first: a file named .osm that holds JSON or PBF is still read correctly.
  std::size_t i = 0;
  if (byte(0) == 0xEF && byte(1) == 0xBB && byte(2) == 0xBF) i = 3;  // UTF-8 byte order mark
  while (i < n && (head[i] == ' ' || head[i] == '\t' || head[i] == '\r' || head[i] == '\n')) ++i;
  if (i < n && head[i] == '{') return {true, {}};
  if (i < n && head[i] == '<') return {false, "osm"};
  const std::string name = file.filename().string();
  const auto ends_with = [&](const std::string& suffix) {
    return name.size() >= suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (byte(0) == 0x1F && byte(1) == 0x8B) return {false, ends_with(".opl.gz") ? "opl.gz" : "osm.gz"};
  if (byte(0) == 'B' && byte(1) == 'Z' && byte(2) == 'h') return {false, ends_with(".opl.bz2") ? "opl.bz2" : "osm.bz2"};
  // PBF: a 4-byte big-endian header length, then a BlobHeader whose field 1 (0x0A) is "OSMHeader".
  if (n >= 15 && byte(4) == 0x0A && std::memcmp(head.data() + 6, "OSMHeader", 9) == 0) return {false, "pbf"};
  if (ends_with(".json")) return {true, {}};
  return {false, {}};
}

std::string slurp(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw base::core::InputError(file.string(), "cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw base::core::InputError(file.string(), "read error");
  return ss.str();
}

using LocationIndex = osmium::index::map::FlexMem<osmium::unsigned_object_id_type, osmium::Location>;
using LocationHandler = osmium::handler::NodeLocationsForWays<LocationIndex, LocationIndex>;

} // namespace

OsmReadResult read_osm_buildings(const std::filesystem::path& file, const OsmReadOptions& options) {
  const std::string name = file.string();
  if (options.bbox && !options.bbox->valid())
    throw base::core::InputError("bbox", "invalid box (want west <= east, south <= north, within lon/lat range)");
  base::core::require_regular_file(file);  // a FIFO is refused, never waited on
  const Source source = detect_format(file);

  OsmReadResult result;
  Collected collected;
  ProblemCounter problems;
  osmium::area::AssemblerConfig config;
  config.problem_reporter = &problems;
  config.create_empty_areas = true;  // an empty area tells us osmium tried and failed
  osmium::TagsFilter filter{false};
  filter.add_rule(false, "building", "no");
  filter.add_rule(true, "building");
  filter.add_rule(false, "building:part", "no");
  filter.add_rule(true, "building:part");
  Manager manager{config, filter};

  LocationIndex positive_ids;
  LocationIndex negative_ids;  // JOSM files and synthetic Overpass geometry nodes use negative ids
  LocationHandler locations{positive_ids, negative_ids};
  locations.ignore_errors();  // a missing node leaves an undefined location, counted per object

  FirstPassHandler first_pass{collected, manager};
  SecondPassHandler second_pass{collected};
  double manager_s = 0.0;
  TimedHandler timed_manager{manager.handler([&](osmium::memory::Buffer&& buffer) {
                               collect_areas(buffer, collected.areas);
                             }),
                             manager_s};

  const auto start = Clock::now();
  try {
    if (source.json) {
      auto parsed = detail::overpass_json_to_buffer(slurp(file), name);
      if (parsed.malformed_elements > 0) collected.skipped["malformed_element"] = parsed.malformed_elements;
      osmium::apply(parsed.buffer, first_pass);
      manager.prepare_for_lookup();
      osmium::apply(parsed.buffer, locations, second_pass, timed_manager);
    } else {
      const osmium::io::File input{name, source.osmium_format};
      {
        osmium::io::Reader reader{input, osmium::osm_entity_bits::relation, osmium::io::read_meta::no};
        osmium::apply(reader, first_pass);
        reader.close();  // rethrows an error of the reader's worker threads
      }
      manager.prepare_for_lookup();
      {
        osmium::io::Reader reader{input, osmium::osm_entity_bits::node | osmium::osm_entity_bits::way,
                                  osmium::io::read_meta::no};
        osmium::apply(reader, locations, second_pass, timed_manager);
        reader.close();
      }
    }
  } catch (const base::core::InputError&) {
    throw;
  } catch (const std::exception& e) {
    // Truncated PBF, malformed XML, bad compression: osmium's message, never a partial result.
    throw base::core::InputError(name, std::string("cannot read OSM data: ") + e.what());
  }
  const double pass_s = seconds_since(start);
  result.assemble_s = manager_s;
  result.read_s = std::max(0.0, pass_s - manager_s);

  FeatureBuilder{collected, problems, result, options}.build();
  const auto by_id = [](const OsmFeature& a, const OsmFeature& b) { return a.id < b.id; };
  std::sort(result.buildings.begin(), result.buildings.end(), by_id);
  std::sort(result.parts.begin(), result.parts.end(), by_id);
  for (auto& [reason, count] : collected.skipped) {
    if (count > 0) result.skipped[reason] = count;
  }
  result.assembler_problems = problems.counts();
  result.building_objects = collected.building_objects;
  result.part_objects = collected.part_objects;

  std::size_t with_holes = 0;
  std::size_t repair = 0;
  for (const auto* list : {&result.buildings, &result.parts}) {
    for (const auto& feature : *list) {
      with_holes += std::any_of(feature.polygons.begin(), feature.polygons.end(),
                                [](const GeoPolygon& p) { return !p.holes.empty(); })
                        ? 1U
                        : 0U;
      repair += feature.needs_repair ? 1U : 0U;
    }
  }
  spdlog::info("{}: {} buildings, {} parts ({} with holes, {} need repair) from {} building and {} part objects; "
               "read {:.3f} s, assemble {:.3f} s",
               name, result.buildings.size(), result.parts.size(), with_holes, repair, result.building_objects,
               result.part_objects, result.read_s, result.assemble_s);
  if (!result.skipped.empty()) {
    std::string reasons;
    for (const auto& [reason, count] : result.skipped) reasons += fmt::format(" {}={}", reason, count);
    spdlog::warn("{}: skipped:{}", name, reasons);
  }
  return result;
}

} // namespace ave::world::osm
