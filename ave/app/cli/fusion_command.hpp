#pragma once
// `ave fusion broad FILE.csv [--json] [--options FILE] [--6d] [--smooth]`: runs the orientation filter
// causally over one BROAD trial (the CSV layout of ../shared/data/imu/broad) and reports the
// benchmark's RMSE over the movement phase.
//   --json     one JSON object: trial, mode, samples, evaluated_samples, total_rmse_deg,
//              heading_rmse_deg, inclination_rmse_deg, output_hash, warnings {reason: count}
//   --options  a key=value file of OrientationFilterOptions (default: the built-in set)
//   --6d       no magnetometer (heading from the gyro only)
//   --smooth   offline mode: also the RMSE of the RTS-smoothed orientation ("smoothed" in JSON:
//              total/heading/inclination_rmse_deg, output_hash); the causal figures are unchanged
// Exit code: 0, or 3 (ExitCode::bad_input) when the file or the options cannot be read.
#include <CLI/CLI.hpp>

namespace ave::app::cli {
void register_fusion_commands(CLI::App& app);
}
