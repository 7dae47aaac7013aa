#include "overpass_json.hpp"

#include "ave/base/core/error.hpp"

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ave::world::osm::detail {
namespace {

using json = nlohmann::json;

// A location that osmium treats as "defined but not valid" (200 degrees), so that a node with
// out-of-range or non-finite coordinates is told apart from a node missing from the file.
constexpr std::int32_t kOutOfRangeCoordinate = 2'000'000'000;

struct JsonNode {
  std::optional<osmium::Location> location;
  std::map<std::string, std::string> tags;
};

struct JsonWay {
  std::vector<std::int64_t> nodes;
  std::map<std::string, std::string> tags;
};

struct JsonMember {
  osmium::item_type type = osmium::item_type::undefined;
  std::int64_t ref = 0;
  std::string role;
};

struct JsonRelation {
  std::vector<JsonMember> members;
  std::map<std::string, std::string> tags;
  bool has_members = false;
};

osmium::Location to_location(double lon_deg, double lat_deg) {
  if (!std::isfinite(lon_deg) || !std::isfinite(lat_deg) || lon_deg < -180.0 || lon_deg > 180.0 ||
      lat_deg < -90.0 || lat_deg > 90.0)
    return osmium::Location{kOutOfRangeCoordinate, kOutOfRangeCoordinate};
  return osmium::Location{lon_deg, lat_deg};
}

// A {"lat":..,"lon":..} object; null (Overpass writes it for nodes clipped by a bbox) or anything
// else without both numbers gives nullopt.
std::optional<osmium::Location> parse_point(const json& point) {
  if (!point.is_object()) return std::nullopt;
  const auto lat = point.find("lat");
  const auto lon = point.find("lon");
  if (lat == point.end() || lon == point.end() || !lat->is_number() || !lon->is_number())
    return std::nullopt;
  return to_location(lon->get<double>(), lat->get<double>());
}

std::map<std::string, std::string> parse_tags(const json& element) {
  std::map<std::string, std::string> tags;
  const auto it = element.find("tags");
  if (it == element.end() || !it->is_object()) return tags;
  for (const auto& [key, value] : it->items())
    tags[key] = value.is_string() ? value.get<std::string>() : value.dump();
  return tags;
}

std::optional<std::int64_t> parse_id(const json& value) {
  if (value.is_number_integer()) return value.get<std::int64_t>();
  return std::nullopt;
}

osmium::item_type member_type(const std::string& type) {
  if (type == "node") return osmium::item_type::node;
  if (type == "way") return osmium::item_type::way;
  if (type == "relation") return osmium::item_type::relation;
  return osmium::item_type::undefined;
}

// Positions that only come as geometry (`out geom` member ways, ways without "nodes") get
// negative node ids, one per distinct position, so that member ways meeting at a point share
// the node there as they do in OSM.
class SyntheticNodes {
public:
  std::int64_t id_for(const std::optional<osmium::Location>& location,
                      std::map<std::int64_t, JsonNode>& nodes) {
    if (!location) return next_id_--;  // no position: a node reference the reader counts as missing
    const auto key = std::make_pair(location->x(), location->y());
    const auto [it, inserted] = ids_.try_emplace(key, next_id_);
    if (inserted) {
      nodes[next_id_].location = *location;
      --next_id_;
    }
    return it->second;
  }

private:
  std::int64_t next_id_ = -1;
  std::map<std::pair<std::int32_t, std::int32_t>, std::int64_t> ids_;
};

void add_tags(osmium::builder::Builder& parent, const std::map<std::string, std::string>& tags) {
  if (tags.empty()) return;
  osmium::builder::TagListBuilder builder{parent};
  for (const auto& [key, value] : tags) builder.add_tag(key, value);
}

} // namespace

OverpassBuffer overpass_json_to_buffer(const std::string& text, const std::string& input_name) {
  json document;
  try {
    document = json::parse(text);
  } catch (const json::parse_error& e) {
    throw base::core::InputError(input_name, std::string("invalid JSON: ") + e.what());
  }
  if (!document.is_object()) throw base::core::InputError(input_name, "not Overpass JSON: the top level is not an object");
  if (const auto remark = document.find("remark"); remark != document.end() && remark->is_string()) {
    // Overpass answers a timed-out or out-of-memory query with HTTP 200, partial elements and a
    // remark; using them would present an incomplete area as complete.
    const auto message = remark->get<std::string>();
    if (message.find("error") != std::string::npos)
      throw base::core::InputError(input_name, "Overpass reports an incomplete result: " + message);
    spdlog::warn("{}: Overpass remark: {}", input_name, message);
  }
  const auto elements = document.find("elements");
  if (elements == document.end() || !elements->is_array())
    throw base::core::InputError(input_name, "not Overpass JSON: no \"elements\" array");

  OverpassBuffer out;
  std::map<std::int64_t, JsonNode> nodes;
  std::map<std::int64_t, JsonWay> ways;
  std::map<std::int64_t, JsonRelation> relations;
  std::map<std::int64_t, osmium::Location> geometry_locations;  // from ways' "geometry", by node id
  SyntheticNodes synthetic;
  // Member ways known only by their geometry; built after all elements are read, because the way
  // may still come as an element of its own later in the file.
  std::vector<std::pair<std::int64_t, const json*>> member_geometries;

  for (const auto& element : *elements) {
    if (!element.is_object()) {
      ++out.malformed_elements;
      continue;
    }
    const auto type_it = element.find("type");
    const auto id_it = element.find("id");
    const std::optional<std::int64_t> id = id_it != element.end() ? parse_id(*id_it) : std::nullopt;
    if (type_it == element.end() || !type_it->is_string() || !id) {
      ++out.malformed_elements;
      continue;
    }
    const auto type = type_it->get<std::string>();
    auto tags = parse_tags(element);
    if (type == "node") {
      auto& node = nodes[*id];
      if (auto location = parse_point(element)) node.location = location;
      if (!tags.empty()) node.tags = std::move(tags);
    } else if (type == "way") {
      auto& way = ways[*id];
      if (!tags.empty()) way.tags = std::move(tags);
      const auto node_ids = element.find("nodes");
      const auto geometry = element.find("geometry");
      const bool has_geometry = geometry != element.end() && geometry->is_array();
      if (node_ids != element.end() && node_ids->is_array() && !node_ids->empty()) {
        std::vector<std::int64_t> refs;
        refs.reserve(node_ids->size());
        for (const auto& ref : *node_ids) {
          if (const auto ref_id = parse_id(ref)) refs.push_back(*ref_id);
        }
        if (refs.size() != node_ids->size()) {
          ++out.malformed_elements;
          continue;
        }
        if (has_geometry && geometry->size() == refs.size()) {
          for (std::size_t i = 0; i < refs.size(); ++i) {
            if (auto location = parse_point((*geometry)[i])) geometry_locations.try_emplace(refs[i], *location);
          }
        }
        if (way.nodes.empty()) way.nodes = std::move(refs);
      } else if (has_geometry && way.nodes.empty()) {
        for (const auto& point : *geometry) way.nodes.push_back(synthetic.id_for(parse_point(point), nodes));
      }
    } else if (type == "relation") {
      auto& relation = relations[*id];
      if (!tags.empty()) relation.tags = std::move(tags);
      const auto members = element.find("members");
      if (members == element.end() || !members->is_array() || relation.has_members) continue;
      relation.has_members = true;
      for (const auto& member : *members) {
        const auto m_type = member.find("type");
        const auto m_ref = member.find("ref");
        const std::optional<std::int64_t> ref = m_ref != member.end() ? parse_id(*m_ref) : std::nullopt;
        if (!member.is_object() || m_type == member.end() || !m_type->is_string() || !ref) {
          ++out.malformed_elements;
          continue;
        }
        JsonMember parsed;
        parsed.type = member_type(m_type->get<std::string>());
        parsed.ref = *ref;
        if (const auto role = member.find("role"); role != member.end() && role->is_string())
          parsed.role = role->get<std::string>();
        if (parsed.type == osmium::item_type::undefined) {
          ++out.malformed_elements;
          continue;
        }
        if (parsed.type == osmium::item_type::way) {
          const auto geometry = member.find("geometry");
          if (geometry != member.end() && geometry->is_array()) member_geometries.emplace_back(*ref, &*geometry);
        }
        relation.members.push_back(std::move(parsed));
      }
    } else {
      // "area", "count" and other derived elements are not OSM data.
      ++out.malformed_elements;
    }
  }

  for (const auto& [way_id, geometry] : member_geometries) {
    auto& way = ways[way_id];
    if (!way.nodes.empty()) continue;
    for (const auto& point : *geometry) way.nodes.push_back(synthetic.id_for(parse_point(point), nodes));
    ++out.ways_from_member_geometry;
  }
  for (const auto& [node_id, location] : geometry_locations) {
    auto& node = nodes[node_id];
    if (!node.location) node.location = location;
  }
  if (out.malformed_elements > 0)
    spdlog::warn("{}: {} malformed or non-OSM elements skipped", input_name, out.malformed_elements);

  // osmium expects nodes before ways before relations (the location index must be filled before
  // ways are seen); std::map already orders each kind by id.
  auto& buffer = out.buffer;
  for (const auto& [id, node] : nodes) {
    if (!node.location) continue;  // a referenced node without position is simply absent, as in an extract
    {
      osmium::builder::NodeBuilder builder{buffer};
      builder.set_id(id).set_visible(true).set_version(1);
      builder.set_location(*node.location);
      add_tags(builder, node.tags);
    }
    buffer.commit();
  }
  for (const auto& [id, way] : ways) {
    {
      osmium::builder::WayBuilder builder{buffer};
      builder.set_id(id).set_visible(true).set_version(1);
      add_tags(builder, way.tags);
      osmium::builder::WayNodeListBuilder node_list{builder};
      for (const auto ref : way.nodes) node_list.add_node_ref(ref);
    }
    buffer.commit();
  }
  for (const auto& [id, relation] : relations) {
    {
      osmium::builder::RelationBuilder builder{buffer};
      builder.set_id(id).set_visible(true).set_version(1);
      add_tags(builder, relation.tags);
      osmium::builder::RelationMemberListBuilder member_list{builder};
      for (const auto& member : relation.members) member_list.add_member(member.type, member.ref, member.role);
    }
    buffer.commit();
  }
  return out;
}

} // namespace ave::world::osm::detail
