#include "ave/app/scene/posed_frame.hpp"

namespace ave::app::scene {

const char* to_string(PoseKind kind) {
  switch (kind) {
    case PoseKind::exif: return "exif";
    case PoseKind::ekf: return "ekf";
    case PoseKind::manual: return "manual";
    case PoseKind::synthetic: return "synthetic";
    case PoseKind::reconstruction: return "reconstruction";
  }
  return "unknown";
}

} // namespace ave::app::scene
