#include "ave/world/model/osm_id.hpp"

namespace ave::world::model {

std::string OsmId::to_string() const {
  const char prefix = type == OsmType::node ? 'n' : type == OsmType::way ? 'w' : 'r';
  return prefix + std::to_string(id);
}

} // namespace ave::world::model
