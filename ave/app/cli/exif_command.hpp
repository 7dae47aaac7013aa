#pragma once
// `ave exif FILE... [--json]`: photo metadata, one file at a time; one bad file never stops the rest.
//   --json   one JSON object per line (JSON Lines), in argument order; the shape is
//            ave::perception::photo::to_exif_json (a file that cannot be read has every field null and
//            "error" set to the reason).
//   default  a short human-readable summary per file on stdout.
// Exit code: 0 when every file was read (warnings allowed), 3 (ExitCode::bad_input) when at
// least one file could not be read.
#include <CLI/CLI.hpp>

namespace ave::app::cli {
void register_exif_command(CLI::App& app);
}
