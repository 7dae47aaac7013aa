#pragma once
// `aved run`: the live daemon from its configuration file (docs/CONFIG.md).
#include <CLI/CLI.hpp>

#include <optional>
#include <string>

namespace aved {

struct RunArguments {
  std::string config;
  bool print_config = false;  // print the effective configuration (defaults filled) and exit
  bool check = false;         // validate the configuration and exit
  double duration_s = 0;      // > 0: stop by itself after this long (tests, benchmarks)
};

void add_run_options(CLI::App& run, RunArguments& args);
// Returns the process exit code. Throws ave::InputError for a bad configuration.
int run_daemon(const RunArguments& args);

} // namespace aved
