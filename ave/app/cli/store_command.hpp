#pragma once
// `ave ingest photos` and `ave db info|check`: the AVE store from the command line.
#include <CLI/CLI.hpp>

namespace ave::app::cli {

// Adds `ingest photos DIR|FILE... --db FILE` and `db info|check --db FILE [--json]` to `app`.
// Exit codes: 0 all ok; 3 some inputs bad (ingest) or the store has problems (db check);
// 4 the store could not be written.
void register_store_commands(CLI::App& app);

} // namespace ave::app::cli
