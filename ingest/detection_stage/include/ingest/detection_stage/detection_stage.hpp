#pragma once
// The daemon's detection stage: posed frames -> detections -> world placements -> world tracks,
// stored. It runs beside ingest and never stalls it.
//
// Threads:
//   - the pipeline thread calls on_posed_frame(): it only copies the event into a bounded queue
//     and gives it a sequence number. Live mode never blocks: when the queue is full the OLDEST
//     waiting frame is dropped (the freshest frames are the useful ones) and counted as skipped.
//     Blocking mode (replay, tests) waits for space instead, so every frame is detected.
//   - N workers, each with its own Detector (not thread-safe), read the image file, detect,
//     compute appearance descriptors and place every detection through the shared raycaster.
//   - one writer takes the workers' results IN SEQUENCE ORDER (a reorder buffer; a skipped
//     frame releases its slot), runs the WorldTracker and writes, on its own Store connection
//     (WAL lets it write beside the pipeline's), one transaction per frame:
//       detections  (detector description, label, score, box; meta: placement status, surface,
//                    range check, p_W_m, cov_W_m2)
//       tracks      when a track is first confirmed (label; meta: tracker_id)
//       track_points for confirmed tracks, with the tentative points before confirmation
//                    (world_id, detection_id, utc_ns/host_ns, filtered p_W_m, device_id; meta:
//                    cov_W_m2, v_W_mps, placement, range_check, confidence)
//     So, in blocking mode, results (and rows) do not depend on the number of workers or on timing.
//
// Failures never stop the stage: an unreadable image is counted (frame_errors) and logged; a
// store write that fails is logged naming the database and counted (write_errors), its
// transaction rolls back, and its track points are retried with the next frame. Committed rows
// are never touched again.
#include "ave/perception/detect/detector_options.hpp"
#include "ingest/pipeline/pipeline_core.hpp"
#include "fusion/placement/placement.hpp"
#include "fusion/tracking/world_tracker.hpp"
#include "ave/world/raycast/raycaster.hpp"

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace ave::ingest::detection_stage {

enum class QueueMode {
  live,      // on_posed_frame never blocks; the oldest waiting frame is skipped when full
  blocking,  // on_posed_frame waits for space; nothing is skipped (replay, tests)
};

struct DetectionStageOptions {
  static constexpr std::size_t kMaxWorkers = 64;
  static constexpr std::size_t kMaxQueue = 4096;
  perception::detect::DetectorOptions detector;  // empty model_path: HOG people detector
  std::size_t workers = 1;           // detector threads, [1, kMaxWorkers]
  std::size_t queue_capacity = 4;    // frames waiting for a worker, [1, kMaxQueue]
  QueueMode mode = QueueMode::live;
  fusion::tracking::TrackerOptions tracker;
  fusion::placement::PlacementOptions placement;
  // A placement whose range contradicts the box height (range check "inconsistent": a box too
  // small or too large for a person or vehicle there, e.g. a distant false positive, or legs
  // hidden so the foot point is not the ground contact) is stored but not tracked unless this is set.
  bool track_range_inconsistent = false;
  std::filesystem::path database;    // the store the pipeline writes; opened read_write
};

// Counters, a consistent-enough snapshot (each value is read atomically on its own).
struct DetectionCounters {
  std::uint64_t frames_received = 0;  // on_posed_frame calls
  std::uint64_t frames_detected = 0;  // frames a detector ran on
  std::uint64_t frames_skipped = 0;   // dropped from the full queue (live) or discarded at stop
  std::uint64_t frame_errors = 0;     // image unreadable or detector failure
  std::uint64_t detections = 0;
  std::uint64_t placed = 0;
  std::uint64_t untracked_range_inconsistent = 0;  // placed, but kept from the tracker (see options)
  std::uint64_t no_hit = 0, wall_hit = 0, out_of_range = 0, invalid_input = 0;  // not placed, by status
  std::uint64_t tracks_confirmed = 0;  // tracks rows written
  std::uint64_t track_points = 0;      // track_points rows written
  std::uint64_t write_errors = 0;      // frame transactions the store refused
  std::uint64_t not_placed() const { return no_hit + wall_hit + out_of_range + invalid_input; }
  // frames_received == frames_detected + frames_skipped + frame_errors once stopped.
};

// The raycaster placements use: the world of an .aveworld cache when given, else the ground
// plane z = 0 (with a warning naming why). Throws ave::base::core::InputError naming a cache it cannot read.
std::shared_ptr<const world::raycast::WorldRaycaster> make_world_raycaster(const std::optional<std::filesystem::path>& world_cache);

class DetectionStage final : public ingest::pipeline::PosedFrameSubscriber {
public:
  // Builds every worker's Detector and opens the store before any thread starts. Throws
  // ave::base::core::InputError for bad options (naming the model file or the option), ave::base::core::InputError /
  // ave::base::core::OutputError from Store::open naming the database; std::invalid_argument for a null world.
  DetectionStage(DetectionStageOptions options, std::shared_ptr<const world::raycast::WorldRaycaster> world);
  ~DetectionStage() override;  // stop()
  DetectionStage(const DetectionStage&) = delete;
  DetectionStage& operator=(const DetectionStage&) = delete;

  // Pipeline thread. Copies the event; live mode returns at once, blocking mode may wait for a
  // worker to free a queue slot. Ignored after stop().
  void on_posed_frame(const ingest::pipeline::PosedFrameEvent& frame) override;

  // Blocking mode: detects and writes everything queued. Live mode: discards what waits in the
  // queue (counted as skipped), finishes the frames already being detected. Joins every thread.
  // Idempotent.
  void stop();

  DetectionCounters counters() const;
  const std::string& detector_description() const;
  const DetectionStageOptions& options() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// "frames 40 received, 12 detected, 28 skipped, 0 errors; 31 detections (30 placed, ...)".
std::string summary(const DetectionCounters& counters);

} // namespace ave::ingest::detection_stage
