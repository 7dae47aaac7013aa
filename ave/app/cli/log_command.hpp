#pragma once
// `ave log info|recover`: AVE's MCAP replay logs from the command line.
#include <CLI/CLI.hpp>

namespace ave::app::cli {

// Adds the `log` subcommand (requiring one of its subcommands) with
//   log info LOG [--json]               channels, counts, time range, chunks, compression, and
//                                       whether the summary is intact (a cut log is scanned)
//   log recover LOG --out FIXED.mcap    salvage a log cut short (kill -9, full disk) into a
//                                       complete file; prints what was kept and cut
// Exit codes: 0 ok; 3 the log is not MCAP or is damaged (`info` on a log without an intact
// summary exits 0 and says so; `recover` exits 0 when it wrote the new file); 4 the output
// could not be written.
void register_log_commands(CLI::App& app);

} // namespace ave::app::cli
