#include "darknet_cfg.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/text.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

namespace ave::perception::detect::internal {
namespace {

struct Section {
  std::string type;
  std::map<std::string, std::string> keys;
  int line = 0;
};

int int_key(const Section& s, const std::string& key, int fallback, const std::filesystem::path& cfg) {
  const auto it = s.keys.find(key);
  if (it == s.keys.end()) return fallback;
  try {
    std::size_t used = 0;
    const int v = std::stoi(it->second, &used);
    if (base::core::trim(it->second.substr(used)).empty()) return v;
  } catch (const std::exception&) {
  }
  throw base::core::InputError(cfg.string(), fmt::format("line {}: [{}] {}={} is not an integer", s.line, s.type, key, it->second));
}

} // namespace

DarknetCfg read_darknet_cfg(const std::filesystem::path& cfg) {
  std::ifstream in(cfg);
  if (!in) throw base::core::InputError(cfg.string(), "cannot open darknet cfg");
  std::vector<Section> sections;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const std::string t(base::core::trim(line));
    if (t.empty() || t[0] == '#' || t[0] == ';') continue;
    if (t[0] == '[') {
      if (t.back() != ']') throw base::core::InputError(cfg.string(), fmt::format("line {}: malformed section header '{}'", n, t));
      sections.push_back({std::string(base::core::trim(t.substr(1, t.size() - 2))), {}, n});
      continue;
    }
    const auto eq = t.find('=');
    if (eq == std::string::npos || sections.empty())
      throw base::core::InputError(cfg.string(), fmt::format("line {}: expected key=value inside a [section], got '{}'", n, t));
    sections.back().keys[std::string(base::core::trim(t.substr(0, eq)))] = base::core::trim(t.substr(eq + 1));
  }
  if (in.bad()) throw base::core::InputError(cfg.string(), "read error");
  if (sections.empty() || (sections[0].type != "net" && sections[0].type != "network"))
    throw base::core::InputError(cfg.string(), "not a darknet cfg (the first section is not [net])");

  DarknetCfg out;
  const Section& net = sections[0];
  out.width_px = int_key(net, "width", 0, cfg);
  out.height_px = int_key(net, "height", 0, cfg);
  out.channels = int_key(net, "channels", 3, cfg);
  if (out.width_px <= 0 || out.height_px <= 0 || out.channels <= 0)
    throw base::core::InputError(cfg.string(), "[net] lacks a positive width, height or channels");

  // Walk the layers tracking each one's output channels, counting convolution weights the way
  // darknet's load_convolutional_weights reads them: biases, then (batch_normalize) scales,
  // rolling mean and variance, then filters * (channels / groups) * size * size.
  std::vector<int> channels;
  std::int64_t floats = 0;
  bool counted = true;
  for (std::size_t i = 1; i < sections.size(); ++i) {
    const Section& s = sections[i];
    const int in_c = channels.empty() ? out.channels : channels.back();
    int c = in_c;
    if (s.type == "convolutional" || s.type == "conv") {
      const int filters = int_key(s, "filters", 1, cfg);
      const int size = int_key(s, "size", 1, cfg);
      const int groups = std::max(1, int_key(s, "groups", 1, cfg));
      const bool bn = int_key(s, "batch_normalize", 0, cfg) != 0;
      if (filters <= 0 || size <= 0 || in_c % groups != 0)
        throw base::core::InputError(cfg.string(), fmt::format("line {}: [convolutional] with filters={} size={} groups={} on {} channels", s.line, filters, size, groups, in_c));
      floats += static_cast<std::int64_t>(filters) * (bn ? 4 : 1) +
                static_cast<std::int64_t>(filters) * (in_c / groups) * size * size;
      c = filters;
    } else if (s.type == "route") {
      const auto it = s.keys.find("layers");
      if (it == s.keys.end()) throw base::core::InputError(cfg.string(), fmt::format("line {}: [route] without layers", s.line));
      std::stringstream ss(it->second);
      std::string item;
      c = 0;
      while (std::getline(ss, item, ',')) {
        int idx = 0;
        try {
          idx = std::stoi(std::string(base::core::trim(item)));
        } catch (const std::exception&) {
          throw base::core::InputError(cfg.string(), fmt::format("line {}: [route] layers '{}' is not a list of integers", s.line, it->second));
        }
        const int here = static_cast<int>(channels.size());
        const int abs_idx = idx < 0 ? here + idx : idx;
        if (abs_idx < 0 || abs_idx >= here)
          throw base::core::InputError(cfg.string(), fmt::format("line {}: [route] refers to layer {} of {}", s.line, idx, here));
        c += channels[static_cast<std::size_t>(abs_idx)];
      }
      c /= std::max(1, int_key(s, "groups", 1, cfg));
    } else if (s.type == "reorg") {
      const int stride = int_key(s, "stride", 2, cfg);
      c = in_c * stride * stride;
    } else if (s.type == "yolo" || s.type == "region" || s.type == "detection") {
      if (out.classes < 0) out.classes = int_key(s, "classes", -1, cfg);
    } else if (s.type == "maxpool" || s.type == "max" || s.type == "avgpool" || s.type == "avg" || s.type == "dropout" ||
               s.type == "shortcut" || s.type == "upsample" || s.type == "softmax" || s.type == "cost") {
      // no weights, channels unchanged
    } else if (counted) {
      counted = false;
      out.uncounted_layer = s.type;
    }
    channels.push_back(c);
  }
  if (counted) out.weight_floats = floats;
  return out;
}

std::int64_t darknet_weights_header_bytes(const std::filesystem::path& weights) {
  std::ifstream in(weights, std::ios::binary);
  if (!in) throw base::core::InputError(weights.string(), "cannot open darknet weights");
  std::int32_t v[3] = {0, 0, 0};
  in.read(reinterpret_cast<char*>(v), sizeof v);
  if (!in) throw base::core::InputError(weights.string(), "darknet weights shorter than their header (truncated or empty)");
  const std::int32_t major = v[0], minor = v[1];
  // darknet stores "seen" as size_t from version 0.2 on.
  return (major * 10 + minor >= 2 && major < 1000 && minor < 1000) ? 12 + 8 : 12 + 4;
}

} // namespace ave::perception::detect::internal
