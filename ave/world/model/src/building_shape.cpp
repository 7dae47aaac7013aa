#include "ave/world/model/building_shape.hpp"

namespace ave::world::model {

std::string_view to_string(RoofShape shape) {
  switch (shape) {
  case RoofShape::flat: return "flat";
  case RoofShape::skillion: return "skillion";
  case RoofShape::gabled: return "gabled";
  case RoofShape::half_hipped: return "half-hipped";
  case RoofShape::hipped: return "hipped";
  case RoofShape::pyramidal: return "pyramidal";
  case RoofShape::dome: return "dome";
  case RoofShape::onion: return "onion";
  case RoofShape::round: return "round";
  case RoofShape::gambrel: return "gambrel";
  case RoofShape::mansard: return "mansard";
  case RoofShape::saltbox: return "saltbox";
  case RoofShape::cone: return "cone";
  }
  return "flat";
}

} // namespace ave::world::model
