#pragma once
// Tracks as Cursor-on-Target 2.0 events for ATAK/WinTAK (docs/EXPORT.md: types, how, ce/le,
// course, times). A CoT file here is a stream: one complete XML document (declaration + <event>)
// per line, as TAK clients and servers exchange them over TCP; a one-track file is an ordinary
// single-event .cot file.
#include "ingest/track_export/track_export.hpp"

#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace ave::ingest::track_export {

enum class CotMode {
  latest,   // one event per track: its latest point (in the time range)
  history,  // one event per point, in time order, all with the track's uid (a replay moves one marker)
};

struct CotOptions {
  CotMode mode = CotMode::latest;
  double stale_s = 60.0;            // stale = time + stale_s; > 0
  std::string uid_prefix = "AVE.track.";  // uid = prefix + track id
  std::string how = "m-a";          // MITRE CoTtypes.xml: m-a = machine, "tracker"
  char affiliation = 'u';           // MIL-STD-2525 affiliation: u = unknown
  // label -> full CoT type, taking precedence over cot_type_for_label()
  std::map<std::string, std::string> type_overrides;
};

// The CoT type for a track label (docs/EXPORT.md table), with `affiliation` as the second atom:
// person "a-u-G", car/truck/motorbike/bicycle "a-u-G-E-V-C", bus "a-u-G-E-V-U-B", anything else
// "a-u-G". The label is matched case-insensitively, whole or by its first word ("car 1" is a car).
std::string cot_type_for_label(std::string_view label, char affiliation = 'u');

// The events, one XML document per string (no trailing newline). With geolocator.has_geoid()
// false every hae and le is cot_unknown (logged once, naming data.source). Throws
// std::invalid_argument for options out of range, ave::base::core::InputError for points that cannot be placed.
std::vector<std::string> cot_events(const ExportData& data, const Geolocator& geolocator, const CotOptions& options = {});

struct CotWriteSummary {
  std::size_t events = 0;
  std::size_t events_without_hae = 0;
};

// Writes cot_events() one per line to `path` atomically (ave/base/core/atomic_file.hpp). Throws
// ave::base::core::OutputError naming `path` when it cannot be written whole.
CotWriteSummary write_cot(const std::filesystem::path& path, const ExportData& data, const Geolocator& geolocator,
                          const CotOptions& options = {});

} // namespace ave::ingest::track_export
