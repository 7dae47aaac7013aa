#pragma once
// One small OSM data set, written as OSM XML and as Overpass JSON in both of Overpass's shapes,
// so the tests can check that every format gives the same features.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ave::world::test {

struct FixtureNode {
  std::int64_t id = 0;
  double lon_deg = 0.0;
  double lat_deg = 0.0;
};

struct FixtureWay {
  std::int64_t id = 0;
  std::vector<std::int64_t> nodes;
  std::map<std::string, std::string> tags;
};

struct FixtureMember {
  std::string type;
  std::int64_t ref = 0;
  std::string role;
};

struct FixtureRelation {
  std::int64_t id = 0;
  std::vector<FixtureMember> members;
  std::map<std::string, std::string> tags;
};

struct Fixture {
  std::vector<FixtureNode> nodes;
  std::vector<FixtureWay> ways;
  std::vector<FixtureRelation> relations;

  const FixtureNode* node(std::int64_t id) const {
    for (const auto& n : nodes) {
      if (n.id == id) return &n;
    }
    return nullptr;
  }
  const FixtureWay* way(std::int64_t id) const {
    for (const auto& w : ways) {
      if (w.id == id) return &w;
    }
    return nullptr;
  }

  std::string to_osm_xml() const;
  // `out body; >; out skel qt;`: tagged ways and relations first, then (untagged) members and nodes.
  std::string to_overpass_body_skel() const;
  // `out geom;`: only tagged ways and relations, with inline geometry; member ways of relations
  // appear only as member geometry, nodes not at all. `tagged` selects what Overpass would output.
  std::string to_overpass_geom() const;
};

// A square of side `size_deg` with its south-west corner at (lon, lat), as 4 nodes from `first_id`.
void add_square(Fixture& f, std::int64_t first_id, double lon_deg, double lat_deg, double size_deg);

// The data set of the reader tests (ids documented in the .cpp).
Fixture reader_fixture();

} // namespace ave::world::test
