#pragma once
// What a replay needs to know about the live run besides its messages: the clock anchor (UTC at a
// host time), the world frame, the device settings of the configuration, and the label. The live
// daemon writes it into its replay log (an MCAP Metadata record named "ave.session", right after
// the header, so it survives a crash); `aved replay` reads it back, so the replay fuses with the
// settings the live run had.
#include "ingest/pipeline/pipeline_core.hpp"

#include <filesystem>
#include <map>
#include <optional>
#include <string>

namespace ave::ingest::pipeline {

inline constexpr const char* session_metadata_name = "ave.session";

struct SessionDescription {
  ClockAnchor clock_anchor;
  ingest::store::WorldRecord world;  // id is not kept (a store's own)
  std::map<std::string, DeviceSettings, std::less<>> devices;
  std::string label;
};

// As the metadata record's name -> value map (values are decimal integers or JSON text).
std::map<std::string, std::string> to_metadata(const SessionDescription& session);
// Throws ave::base::core::InputError naming `input` for a record that is not a valid description.
SessionDescription session_from_metadata(const std::map<std::string, std::string>& metadata, const std::string& input);

// DeviceSettings <-> JSON (the same keys as a device entry of the daemon's configuration:
// fusion_group, imu, kind, extrinsics {R_B_C, t_B_C_m}, intrinsics {fx_px, fy_px, cx_px, cy_px},
// clock {ClockModelOptions keys}).
nlohmann::json to_json(const DeviceSettings& settings);
DeviceSettings device_settings_from_json(const nlohmann::json& j, const std::string& input);

} // namespace ave::ingest::pipeline
