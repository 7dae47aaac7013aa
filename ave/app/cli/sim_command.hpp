#pragma once
// `ave sim`: simulate a phone's sensors along a scenario and write the log directory
// (fusion/sim/FORMAT.md) with its ground truth.
//   --scenario walk|pan|vehicle|stationary   --duration S   --seed N   --out DIR
//   [--no-mag-disturbance] [--gnss-outage START,DURATION]... [--gnss-rate HZ] [--anchor LAT,LON]
// Exit codes: 0 written; 2 bad command line; 3 bad input (geoid grid unreadable);
// 4 the log could not be written.
#include <CLI/CLI.hpp>

namespace ave::app::cli {
void register_sim_commands(CLI::App& app);
}
