#include "ave/world/model/geometry.hpp"

#include <limits>
#include <stdexcept>

namespace ave::world::model {

void Mesh::append(const Mesh& other) {
  if (positions_m.size() + other.positions_m.size() > std::numeric_limits<std::uint32_t>::max())
    throw std::length_error("mesh exceeds 2^32 vertices");
  const auto offset = static_cast<std::uint32_t>(positions_m.size());
  positions_m.insert(positions_m.end(), other.positions_m.begin(), other.positions_m.end());
  normals.insert(normals.end(), other.normals.begin(), other.normals.end());
  uvs_m.insert(uvs_m.end(), other.uvs_m.begin(), other.uvs_m.end());
  indices.reserve(indices.size() + other.indices.size());
  for (std::uint32_t i : other.indices) indices.push_back(i + offset);
}

} // namespace ave::world::model
