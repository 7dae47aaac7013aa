// A test-only `ave` with just the render command, with main.cpp's exit-code mapping, so the
// command is tested before (and independently of) its registration in the real program.
#include "commands.hpp"
#include "render_command.hpp"

#include "ave/core/error.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  CLI::App app{"ave (render only, for tests)"};
  app.require_subcommand(1);
  ave::cli::register_render_command(app);
  auto code = [](ave::ExitCode c) { return static_cast<int>(c); };
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : code(ave::ExitCode::usage);
  } catch (const ave::cli::CommandExit& e) {
    return code(e.code);
  } catch (const ave::InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return code(ave::ExitCode::bad_input);
  } catch (const ave::OutputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return code(ave::ExitCode::output_failed);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "internal error: %s\n", e.what());
    return code(ave::ExitCode::failure);
  }
  return 0;
}
