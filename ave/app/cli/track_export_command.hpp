#pragma once
// `ave track export`: the store's tracks as Cursor-on-Target events (ATAK/WinTAK) or GeoJSON.
#include <CLI/CLI.hpp>

namespace ave::app::cli {

// Adds `export --db DB --format cot|geojson --out FILE [--session ID] [--from ISO] [--to ISO]
// [--history] [--stale-s S] [--geoid GTX]` to the `track` subcommand `track_cmd`. Exit codes: 0 ok
// (also when nothing matched: an empty file is written); 3 the store or an option value is
// unusable; 4 the output could not be written. docs/EXPORT.md describes both formats.
void register_track_export_command(CLI::App& track_cmd);

} // namespace ave::app::cli
