#include "commands.hpp"
#include "run_app.hpp"
#include "exif_command.hpp"
#include "store_command.hpp"
#include "fusion_command.hpp"
#include "sim_command.hpp"
#include "render_command.hpp"
#include "view_command.hpp"
#include "log_command.hpp"
#include "log_synth_command.hpp"
#include "detect_command.hpp"
#include "track_mot_command.hpp"
#include "track_score_command.hpp"
#include "track_export_command.hpp"

#include "ave/base/core/error.hpp"

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <exception>
#include <string>

namespace {

void configure_logging(const std::string& level) {
  // Logs go to stderr so that --json output on stdout stays machine-readable.
  auto logger = spdlog::stderr_color_mt("ave");
  logger->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  logger->set_level(spdlog::level::from_str(level));
  spdlog::set_default_logger(logger);
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"AVE: an Augmented Virtual Environment from phones, rigs, OpenStreetMap and terrain"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical or off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_subcommand("version", "Print the AVE version")->callback([] { std::puts("ave 0.1.0"); });
  ave::app::cli::register_demo_commands(app, ave::app::cli::register_world_commands(app));
  ave::app::cli::register_exif_command(app);
  ave::app::cli::register_store_commands(app);
  ave::app::cli::register_fusion_commands(app);
  ave::app::cli::register_sim_commands(app);
  ave::app::cli::register_render_command(app);
  ave::app::cli::register_view_command(app);
  ave::app::cli::register_log_commands(app);
  ave::app::cli::register_log_synth_command(*app.get_subcommand("log"));
  ave::app::cli::register_detect_command(app);
  auto* track = app.add_subcommand("track", "Tracks of people and vehicles: from camera frames, scores, exports");
  track->require_subcommand(1);
  ave::app::cli::register_track_mot_command(*track);
  ave::app::cli::register_track_score_command(*track);
  ave::app::cli::register_track_export_command(*track);

  app.parse_complete_callback([&] { configure_logging(log_level); });
  return ave::app::cli::run_app(app, argc, argv);
}
