// `ave fusion broad`: see fusion_command.hpp.
#include "fusion_command.hpp"

#include "ave/base/core/error.hpp"
#include "fusion/orientation/broad.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

namespace ave::app::cli {
namespace {

struct FusionBroadArgs {
  std::string file;
  std::string options_file;
  bool json = false;
  bool six_d = false;
  bool smooth = false;
};

nlohmann::json warnings_json(const fusion::orientation::OrientationWarnings& w) {
  return {{"non_finite_samples", w.non_finite_samples},   {"late_samples", w.late_samples},
          {"duplicate_samples", w.duplicate_samples},     {"gaps", w.gaps},
          {"stuck_sensor_runs", w.stuck_sensor_runs},     {"stuck_samples_dropped", w.stuck_samples_dropped},
          {"accel_rejected", w.accel_rejected},           {"mag_rejected", w.mag_rejected},
          {"mag_reference_changes", w.mag_reference_changes}, {"covariance_repairs", w.covariance_repairs}};
}

void run_fusion_broad(const FusionBroadArgs& args) {
  fusion::orientation::OrientationFilterOptions options;
  if (!args.options_file.empty()) {
    std::ifstream in(args.options_file);
    if (!in) throw base::core::InputError(args.options_file, "cannot open");
    std::stringstream text;
    text << in.rdbuf();
    options = fusion::orientation::OrientationFilterOptions::parse(text.str(), args.options_file);
  }
  if (args.six_d) options.mode = fusion::orientation::OrientationMode::imu_6d;
  const fusion::orientation::BroadTrial trial = fusion::orientation::read_broad_csv(args.file);
  const fusion::orientation::BroadRun run = fusion::orientation::run_broad(trial, options, args.smooth);
  const char* mode = options.mode == fusion::orientation::OrientationMode::imu_6d ? "imu_6d" : "marg_9d";
  if (args.json) {
    nlohmann::json j = {{"trial", run.trial},
                              {"file", args.file},
                              {"mode", mode},
                              {"samples", run.samples},
                              {"evaluated_samples", run.errors.evaluated_samples},
                              {"total_rmse_deg", run.errors.total_rmse_deg},
                              {"heading_rmse_deg", run.errors.heading_rmse_deg},
                              {"inclination_rmse_deg", run.errors.inclination_rmse_deg},
                              {"output_hash", fmt::format("{:016x}", run.output_hash)},
                              {"warnings", warnings_json(run.warnings)}};
    if (run.smoothed_errors) {
      j["smoothed"] = {{"total_rmse_deg", run.smoothed_errors->total_rmse_deg},
                       {"heading_rmse_deg", run.smoothed_errors->heading_rmse_deg},
                       {"inclination_rmse_deg", run.smoothed_errors->inclination_rmse_deg},
                       {"output_hash", fmt::format("{:016x}", run.smoothed_hash)}};
    }
    std::fputs((j.dump() + "\n").c_str(), stdout);
    return;
  }
  std::fputs(fmt::format("{} ({}, {} samples, {} evaluated)\n  total RMSE {:.2f} deg, heading {:.2f} deg, "
                         "inclination {:.2f} deg\n  warnings: accel rejected {}, mag rejected {}, "
                         "mag reference changes {}, other {}\n",
                         run.trial, mode, run.samples, run.errors.evaluated_samples, run.errors.total_rmse_deg,
                         run.errors.heading_rmse_deg, run.errors.inclination_rmse_deg, run.warnings.accel_rejected,
                         run.warnings.mag_rejected, run.warnings.mag_reference_changes,
                         run.warnings.total() - run.warnings.accel_rejected - run.warnings.mag_rejected -
                             run.warnings.mag_reference_changes)
                 .c_str(),
             stdout);
  if (run.smoothed_errors) {
    std::fputs(fmt::format("  RTS smoothed (offline): total RMSE {:.2f} deg, heading {:.2f} deg, inclination {:.2f} deg\n",
                           run.smoothed_errors->total_rmse_deg, run.smoothed_errors->heading_rmse_deg,
                           run.smoothed_errors->inclination_rmse_deg)
                   .c_str(),
               stdout);
  }
}

} // namespace

void register_fusion_commands(CLI::App& app) {
  CLI::App* fusion_cmd = app.add_subcommand("fusion", "Sensor fusion tools");
  fusion_cmd->require_subcommand(1);
  auto args = std::make_shared<FusionBroadArgs>();
  CLI::App* broad = fusion_cmd->add_subcommand(
      "broad", "Run the orientation filter over a BROAD trial CSV and report the benchmark's RMSE");
  broad->add_option("file", args->file, "trial CSV (t_s, gyr, acc, mag, q, movement)")->required();
  broad->add_flag("--json", args->json, "print one JSON object");
  broad->add_option("--options", args->options_file, "OrientationFilterOptions key=value file");
  broad->add_flag("--6d", args->six_d, "no magnetometer");
  broad->add_flag("--smooth", args->smooth,
                  "offline: also report the RMSE of the Rauch-Tung-Striebel smoothed orientation");
  broad->callback([args] { run_fusion_broad(*args); });
}

} // namespace ave::app::cli
