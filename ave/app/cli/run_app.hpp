#pragma once
// Parses and runs a command-line app with AVE's exception to exit-code mapping (README: 0 ok,
// 1 internal error, 2 bad command line, 3 bad input, 4 output failed). Used by `ave`'s main().
#include "commands.hpp"

#include "ave/base/core/error.hpp"

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <exception>

namespace ave::app::cli {

inline int run_app(CLI::App& app, int argc, char** argv) {
  const auto to_int = [](base::core::ExitCode c) { return static_cast<int>(c); };
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : to_int(base::core::ExitCode::usage);
  } catch (const CommandExit& e) {
    return to_int(e.code);
  } catch (const base::core::InputError& e) {
    spdlog::error("{}", e.what());
    return to_int(base::core::ExitCode::bad_input);
  } catch (const base::core::OutputError& e) {
    spdlog::error("{}", e.what());
    return to_int(base::core::ExitCode::output_failed);
  } catch (const std::exception& e) {
    spdlog::critical("internal error: {}", e.what());
    return to_int(base::core::ExitCode::failure);
  }
  return 0;
}

} // namespace ave::app::cli
