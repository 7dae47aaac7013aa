#pragma once
// `aved replay`: a recorded log through the same PipelineCore a live run uses, on a simulated
// host clock taken from the log. Messages go in file order (the order the live daemon accepted
// them; equal timestamps keep it), so two replays of one log write identical store rows and
// publish identical frames whatever the pacing.
#include "ingest/pipeline/pipeline_core.hpp"
#include "ingest/pipeline/session_description.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

namespace ave::ingest::pipeline {

struct ReplayOptions {
  double speed = 1.0;       // multiple of real time, (0, 1000]; ignored when fast
  bool fast = false;        // as fast as the pipeline goes
  std::size_t max_batch = 512;
  // Called about once per second of log time with (messages done, log time done ns).
  std::function<void(std::uint64_t, std::int64_t)> progress;
  std::string label;        // the store session's label; empty: "replay of <log file name>"
};

struct ReplayResult {
  std::int64_t session_id = 0;
  std::uint64_t messages = 0;
  std::int64_t log_span_ns = 0;   // last - first host time
  double wall_s = 0;              // steady clock, for the speed report only
  PipelineCounters counters;
  bool log_complete = true;       // false: the log was cut short (crash) and read to its last chunk
};

// The session description of a log; throws ave::base::core::InputError naming the log when it has none.
SessionDescription read_session_description(const std::filesystem::path& log);

// Throws ave::base::core::InputError for a log that cannot be read (corrupt data mid-file), ave::base::core::OutputError
// when the store cannot be written. A log cut short is replayed up to its last complete chunk.
ReplayResult replay_log(const std::filesystem::path& log, ingest::store::Store& store, std::shared_ptr<const base::geo::Egm96Geoid> geoid,
                        const std::vector<PosedFrameSubscriber*>& subscribers, const ReplayOptions& options);

// The world record with this description's name and anchor, added when absent. Throws
// ave::base::core::InputError when a world of that name has another anchor or zone.
ingest::store::WorldRecord ensure_world(ingest::store::Store& store, const ingest::store::WorldRecord& world, const std::string& input);

} // namespace ave::ingest::pipeline
