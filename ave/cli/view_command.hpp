#pragma once
// `ave view --world W.aveworld [--db DB] [--fullscreen] [--monitor N] [--span] [--no-ui] [--tour]
//           [--kiosk] [--snapshot-dir DIR] [--frames N] [--screenshot FILE.png] [--size WxH]`:
// the interactive viewer (ave_viewer). Without a display (or with --snapshot-dir) it writes
// headless snapshots instead. Exit codes: 0; 2 bad command line; 3 (bad_input) when the world or
// the store cannot be read, an option is invalid, or there is no display and no --snapshot-dir;
// 4 (output_failed) when a snapshot or screenshot cannot be written; 1 when OpenGL fails.
#include <CLI/CLI.hpp>

namespace ave::cli {
void register_view_command(CLI::App& app);
}
