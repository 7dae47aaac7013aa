#pragma once
#include <CLI/CLI.hpp>

namespace ave::app::cli {

// `ave log synth`: a replay log of a simulated phone in a world, with photos from the synthetic
// camera (what replay_logs/ are made of). Added under the `log` subcommand.
void register_log_synth_command(CLI::App& log_cmd);

} // namespace ave::app::cli
