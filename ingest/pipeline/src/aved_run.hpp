#pragma once
// `aved run`: the live daemon from its configuration file (docs/CONFIG.md).
#include <CLI/CLI.hpp>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#if AVE_HAVE_DETECTION
#include "ingest/detection_stage/detection_stage.hpp"
#else
#include "ingest/pipeline/pipeline_core.hpp"
namespace ave::ingest::detection_stage {
// Stand-in where the detection stage is not part of the build; never constructed.
class DetectionStage final : public ingest::pipeline::PosedFrameSubscriber {
public:
  void on_posed_frame(const ingest::pipeline::PosedFrameEvent&) override {}
  void stop() {}
};
} // namespace ave::ingest::detection_stage
#endif

namespace ave::ingest::config {
struct DaemonConfig;
}

namespace aved {

struct RunArguments {
  std::string config;
  bool print_config = false;  // print the effective configuration (defaults filled) and exit
  bool check = false;         // validate the configuration and exit
  double duration_s = 0;      // > 0: stop by itself after this long (tests, benchmarks)
};

void add_run_options(CLI::App& run, RunArguments& args);
// Returns the process exit code. Throws ave::base::core::InputError for a bad configuration.
int run_daemon(const RunArguments& args);

// The detection stage `cfg.detection` asks for, writing to the store `db` (null when detection is
// disabled or not part of this build). `blocking`: replay (every frame detected, deterministic);
// otherwise live (skips the oldest waiting frame when the queue is full, never stalls ingest).
// Throws ave::base::core::InputError naming the model or world cache it cannot load.
std::unique_ptr<ave::ingest::detection_stage::DetectionStage> make_detection_stage(const ave::ingest::config::DaemonConfig& cfg,
                                                                     const std::filesystem::path& db, bool blocking);
// Logs the stage's counters (info), naming `what` ("aved", "replay <log>"); nothing for null.
void log_detection_counters(const ave::ingest::detection_stage::DetectionStage* stage, const std::string& what);

} // namespace aved
