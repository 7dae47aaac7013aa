#pragma once
// The built world: what `ave world build` writes and the viewer loads.
#include "ave/world/model/building_shape.hpp"
#include "ave/world/model/geometry.hpp"
#include "ave/world/model/osm_id.hpp"

#include <optional>
#include <string>
#include <vector>

namespace ave::world::model {

// One building:part volume (or the building's own outline when it has no parts).
struct BuiltVolume {
  OsmId id;
  BuildingShape shape;
  Mesh mesh;  // closed where the footprint was valid
};

struct BuiltBuilding {
  OsmId id;
  Tags tags;
  double base_z_m = 0.0;  // ground under the building: lowest terrain height under the footprint
  std::vector<BuiltVolume> volumes;
};

// Where the world frame W sits on the Earth.
struct WorldAnchor {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  int utm_zone = 0;  // 1..60; 0 for UPS
  bool northern_hemisphere = true;
  double easting_m = 0.0;   // UTM coordinates of W's origin
  double northing_m = 0.0;
};

struct WorldModel {
  WorldAnchor anchor;
  std::vector<BuiltBuilding> buildings;
  std::optional<Mesh> terrain;
  std::string attribution;  // e.g. "© OpenStreetMap contributors; SRTM data courtesy of NASA/USGS"
};

} // namespace ave::world::model
