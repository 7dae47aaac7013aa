#pragma once
#include <CLI/CLI.hpp>

namespace ave::app::cli {

// `ave track mot`: a calibrated camera's numbered frames -> MOTChallenge result files.
void register_track_mot_command(CLI::App& track_cmd);

} // namespace ave::app::cli
