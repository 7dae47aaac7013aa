// `ave track score`: see track_score_command.hpp.
#include "track_score_command.hpp"

#include "commands.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/core/json_text.hpp"
#include "fusion/mot/mot_file.hpp"
#include "fusion/mot/mot_metrics.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <utility>

namespace ave::app::cli {
namespace {

struct ScoreArgs {
  std::string gt;
  std::string result;
  bool world = false;
  std::optional<double> threshold;
  std::string frames;
  bool devkit_switches = false;
  bool json = false;
};

// "FIRST-LAST" (both >= 1, FIRST <= LAST) -> the pair; nullopt when malformed.
std::optional<std::pair<int, int>> parse_frame_range(const std::string& s) {
  const auto dash = s.find('-');
  if (dash == std::string::npos) return std::nullopt;
  int first = 0, last = 0;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  const auto r1 = std::from_chars(b, b + dash, first);
  const auto r2 = std::from_chars(b + dash + 1, e, last);
  if (r1.ec != std::errc() || r1.ptr != b + dash || r2.ec != std::errc() || r2.ptr != e) return std::nullopt;
  if (first < 1 || last < first) return std::nullopt;
  return std::make_pair(first, last);
}

void run_score(const ScoreArgs& args) {
  fusion::mot::EvalOptions options;
  options.mode = args.world ? fusion::mot::MatchMode::world : fusion::mot::MatchMode::image;
  options.threshold = args.threshold;
  options.devkit_switch_rule = args.devkit_switches;
  if (!args.frames.empty()) {
    const auto range = parse_frame_range(args.frames);  // validated when parsed (see the check)
    options.first_frame = range->first;
    options.last_frame = range->second;
  }
  const fusion::mot::MotSequence gt = fusion::mot::read_mot_file(args.gt);
  const fusion::mot::MotSequence result = fusion::mot::read_mot_file(args.result);
  spdlog::debug("{}: {} rows; {}: {} rows", args.gt, gt.rows.size(), args.result, result.rows.size());
  const fusion::mot::MotMetrics m = fusion::mot::evaluate_mot(gt, result, options);
  if (m.gt_boxes == 0) spdlog::warn("{}: no ground-truth rows to score in the chosen frames", args.gt);
  if (args.json) {
    nlohmann::json j = fusion::mot::metrics_json(m);
    j["gt_file"] = args.gt;
    j["result_file"] = args.result;
    std::puts(ave::base::core::json_text(j).c_str());
  } else {
    std::fputs(fmt::format("ground truth: {}\nresult:       {}\n", args.gt, args.result).c_str(), stdout);
    std::fputs(fusion::mot::format_metrics_table(m).c_str(), stdout);
  }
}

}  // namespace

void register_track_score_command(CLI::App& track_cmd) {
  auto args = std::make_shared<ScoreArgs>();
  CLI::App* cmd = track_cmd.add_subcommand(
      "score", "Score a MOTChallenge result file against ground truth (MOTA, MOTP, IDF1, ...)");
  cmd->add_option("--gt", args->gt, "Ground truth, MOTChallenge text (gt.txt)")->required();
  cmd->add_option("--result", args->result, "Tracker output, MOTChallenge text")->required();
  cmd->add_flag("--world", args->world, "Match ground positions (x, y in metres) instead of image boxes");
  cmd->add_option("--threshold", args->threshold, "Match threshold: IoU (default 0.5) or metres with --world (default 1)")
      ->check(CLI::Validator(
          [](std::string& s) -> std::string {
            double v = 0.0;
            const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
            if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v) || v <= 0.0)
              return "must be a positive number";
            return {};
          },
          "X"));
  cmd->add_option("--frames", args->frames, "Score only frames FIRST-LAST (inclusive), e.g. 1-200")
      ->check(CLI::Validator(
          [](std::string& s) -> std::string {
            return parse_frame_range(s) ? std::string() : std::string("must be FIRST-LAST with 1 <= FIRST <= LAST");
          },
          "FIRST-LAST"));
  cmd->add_flag("--devkit-switches", args->devkit_switches,
                "Count an id switch only when the person was in the previous frame (MOTChallenge devkit)");
  cmd->add_flag("--json", args->json, "Print one JSON object instead of a table");
  cmd->callback([args] {
    // An IoU above 1 can only be caught once --world is known.
    if (!args->world && args->threshold && *args->threshold > 1.0) {
      spdlog::error("--threshold {} is an IoU and must be at most 1 (or use --world for metres)", *args->threshold);
      throw CommandExit{base::core::ExitCode::usage};
    }
    run_score(*args);
  });
}

}  // namespace ave::app::cli
