#pragma once
// What AVE needs from a darknet .cfg before OpenCV loads it: the input size ([net] width/height),
// the class count, and how many bytes the .weights file must have. OpenCV 4.6 reads a truncated
// .weights file without complaint (the missing weights stay uninitialised), so the size check
// is ours.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace ave::perception::detect::internal {

struct DarknetCfg {
  int width_px = 0, height_px = 0, channels = 3;
  int classes = -1;  // from the first [yolo]/[region] section; -1 when none says
  // Number of float32 weights the layers need; nullopt when the cfg has a layer type whose
  // weights we do not count (then the size check is skipped).
  std::optional<std::int64_t> weight_floats;
  std::string uncounted_layer;  // the first such layer type
};

// Throws ave::base::core::InputError naming `cfg` when it cannot be read or is not a darknet cfg.
DarknetCfg read_darknet_cfg(const std::filesystem::path& cfg);

// The size of the .weights header (major, minor, revision, seen: 16 or 20 bytes), read from the
// file as darknet's load_weights does. Throws ave::base::core::InputError naming `weights` when it is shorter
// than a header.
std::int64_t darknet_weights_header_bytes(const std::filesystem::path& weights);

} // namespace ave::perception::detect::internal
