// `ave sim`: a thin front end to ave::fusion::sim::simulate and write_sim_log.
#include "sim_command.hpp"

#include "ave/base/core/error.hpp"
#include "fusion/sim/sim_log_io.hpp"
#include "fusion/sim/simulator.hpp"

#include <spdlog/spdlog.h>

#include <charconv>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ave::app::cli {
namespace {

struct SimArgs {
  std::string scenario = "walk";
  double duration_s = 60.0;
  std::uint64_t seed = 1;
  std::string out;
  bool no_mag_disturbance = false;
  std::vector<std::string> gnss_outages;
  double gnss_rate_hz = 1.0;
  std::string anchor;
};

// "A,B" -> two finite numbers; throws InputError naming the option.
std::pair<double, double> parse_pair(const std::string& text, const std::string& option) {
  const std::size_t comma = text.find(',');
  if (comma == std::string::npos || text.find(',', comma + 1) != std::string::npos)
    throw base::core::InputError(option, "expected two numbers separated by a comma, got '" + text + "'");
  auto number = [&](std::string_view s) {
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || ptr != s.data() + s.size() || s.empty() || !std::isfinite(v))
      throw base::core::InputError(option, "'" + std::string(s) + "' is not a number");
    return v;
  };
  const std::string_view all(text);
  return {number(all.substr(0, comma)), number(all.substr(comma + 1))};
}

void run_sim(const SimArgs& args) {
  fusion::sim::SimOptions options;
  try {
    options.scenario = fusion::sim::scenario_from_string(args.scenario);
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError("--scenario", e.what());
  }
  options.duration_s = args.duration_s;
  options.seed = args.seed;
  options.gnss.rate_hz = args.gnss_rate_hz;
  if (args.no_mag_disturbance) {
    options.mag.random_disturbances = false;
    options.mag.disturbances.clear();
  }
  for (const std::string& w : args.gnss_outages) {
    const auto [start_s, duration_s] = parse_pair(w, "--gnss-outage");
    if (start_s < 0.0 || duration_s <= 0.0) throw base::core::InputError("--gnss-outage", "START must be >= 0 and DURATION > 0, got '" + w + "'");
    options.gnss.outages.push_back({start_s, duration_s});
  }
  if (!args.anchor.empty()) {
    const auto [lat, lon] = parse_pair(args.anchor, "--anchor");
    if (lat < -80.0 || lat > 84.0 || lon < -180.0 || lon > 180.0)
      throw base::core::InputError("--anchor", "expected LAT in [-80, 84] (UTM) and LON in [-180, 180]");
    options.anchor = {lat, lon};
  }

  fusion::sim::SimLog log;
  try {
    log = fusion::sim::simulate(options);
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError("ave sim options", e.what());
  }
  fusion::sim::write_sim_log(log, args.out);
  spdlog::info("{}: {} s of '{}' (seed {}): {} gyro, {} accel, {} mag, {} GNSS fixes, {} frames, {} truth rows", args.out,
               options.duration_s, fusion::sim::to_string(options.scenario), options.seed, log.gyro.size(), log.accel.size(),
               log.mag.size(), log.gnss.size(), log.frames.size(), log.truth.size());
}

} // namespace

void register_sim_commands(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* cmd = app.add_subcommand("sim", "Simulate phone sensors (IMU, magnetometer, GNSS, camera timing) with ground truth");
  cmd->add_option("--scenario", args->scenario, "walk, pan, vehicle or stationary")
      ->check(CLI::IsMember({"walk", "pan", "vehicle", "stationary", "static"}))
      ->capture_default_str();
  cmd->add_option("--duration", args->duration_s, "Seconds of simulated time")
      ->check(CLI::Range(0.001, 86400.0))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Random seed: the same seed writes the same bytes")->capture_default_str();
  cmd->add_option("--out", args->out, "Output directory (created; its log files are replaced)")->required();
  cmd->add_flag("--no-mag-disturbance", args->no_mag_disturbance, "No magnetic disturbances (nearby magnets)");
  cmd->add_option("--gnss-outage", args->gnss_outages, "START,DURATION in seconds: no GNSS fixes then (repeatable)");
  cmd->add_option("--gnss-rate", args->gnss_rate_hz, "GNSS fix rate, Hz")->check(CLI::Range(1.0, 10.0))->capture_default_str();
  cmd->add_option("--anchor", args->anchor, "World anchor LAT,LON in degrees (default Monaco 43.7384,7.4246)");
  cmd->callback([args] { run_sim(*args); });
}

} // namespace ave::app::cli
