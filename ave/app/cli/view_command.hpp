#pragma once
// `ave view --world W.aveworld [--db DB] [--fullscreen] [--monitor N] [--span] [--no-ui] [--tour]
//           [--kiosk] [--snapshot-dir DIR] [--frames N] [--screenshot FILE.png] [--size WxH]
//           [--live SOCKET|HOST:PORT [--token-file F]]`:
// the interactive viewer (ave_viewer). Without a display (or with --snapshot-dir) it writes
// headless snapshots instead. With --live the frames come from aved's published stream
// (docs/PUBLISH.md), shown in the displayed frame they arrive in, and with --db the store's
// earlier frames as well; headless snapshots then hold the store's frames and what had arrived
// from the stream by then (usually nothing: it connects in the background). Exit codes: 0; 2 bad command line; 3 (bad_input) when the world or
// the store cannot be read, an option is invalid, or there is no display and no --snapshot-dir;
// 4 (output_failed) when a snapshot or screenshot cannot be written; 1 when OpenGL fails.
#include <CLI/CLI.hpp>

namespace ave::app::cli {
void register_view_command(CLI::App& app);
}
