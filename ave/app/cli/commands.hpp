#pragma once
// Subcommand registration for the `ave` program. Each register_* adds its subcommands to the
// app and sets their callbacks; a callback returns through CommandExit to give its exit code.
#include "ave/base/core/error.hpp"

#include <CLI/CLI.hpp>

namespace ave::app::cli {

// Thrown by a subcommand's callback to end the program with a specific code (after it has
// already printed what went wrong).
struct CommandExit {
  base::core::ExitCode code;
};

// Returns the `world` subcommand so other registrations can add to it.
CLI::App& register_world_commands(CLI::App& app);
void register_demo_commands(CLI::App& app, CLI::App& world_cmd);

} // namespace ave::app::cli
