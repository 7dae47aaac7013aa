#pragma once
// The fusion path on simulated detections, and its scores: every camera's frames in time order →
// placement (with the ESTIMATED pose and its covariance) → Sighting → WorldTracker; then the world
// tracks are sampled on a common time grid and scored with evaluate_mot in world mode (1 m)
// against the ground truth of the objects some camera could see, and each true detection's
// placement is compared with the object's true foot point.
#include "fusion/crowd_sim/crowd_sim.hpp"
#include "fusion/mot/mot_metrics.hpp"
#include "fusion/placement/placement.hpp"
#include "fusion/tracking/world_tracker.hpp"

#include <array>
#include <map>
#include <string>

namespace ave::fusion::crowd_sim {

// The tracker's options for this job: confirm after 3 sightings within 1 s (cameras run at 2–5 Hz,
// so a single 2 Hz camera can confirm), coast 3 s, position floor 0.3 m.
fusion::tracking::TrackerOptions default_tracker_options();

struct PipelineOptions {
  fusion::placement::PlacementOptions placement;
  fusion::tracking::TrackerOptions tracker = default_tracker_options();
  // Sightings whose range cross-check says inconsistent are left out of tracking.
  bool drop_range_inconsistent = true;
  // Sightings whose placement is vaguer than this (largest horizontal standard deviation, m) are
  // left out of tracking: grazing rays at long range carry little and start false tracks.
  double max_sighting_sigma_m = 2.0;
  // A person's centre is not exactly above the foot pixel: added (isotropically, horizontally)
  // to a person sighting's covariance. (Vehicles get theirs from placement's HeightPrior.)
  double person_extent_sigma_m = 0.15;
  // Scoring: the common grid, and how long a track's last filtered state is carried forward
  // (predicted with its velocity) to a grid time.
  double grid_rate_hz = 10.0;
  double hold_s = 1.0;
  double match_threshold_m = 1.0;
};

// One detection's placement, for the statistics.
struct PlacementRecord {
  int camera = 0;
  CameraKind kind = CameraKind::fixed;
  int truth_object = -1;  // -1: false alarm
  ObjectClass truth_class = ObjectClass::person;
  fusion::placement::PlacementStatus status = fusion::placement::PlacementStatus::invalid_input;
  fusion::placement::RangeConsistency range = fusion::placement::RangeConsistency::unknown;
  double error_m = -1.0;  // horizontal |placed − true foot| (placed true detections only)
  bool tracked = false;   // passed to the tracker
  double sighting_error_m = -1.0;  // horizontal |sighting − true foot| (tracked true detections;
                                   // and, for people, its extent sigma added)
};

struct ErrorStats {
  std::size_t detections = 0;  // true detections
  std::size_t placed = 0;
  double median_m = 0.0, p95_m = 0.0, mean_m = 0.0;  // over placed true detections
  double no_hit_fraction = 0.0, wall_hit_fraction = 0.0, out_of_range_fraction = 0.0, invalid_fraction = 0.0;
  double range_inconsistent_fraction = 0.0;  // of the placed
  std::size_t tracked = 0;                   // given to the tracker
  double sighting_median_m = 0.0, sighting_p95_m = 0.0;  // their sighting_error_m
};

struct Scores {
  fusion::mot::MotMetrics people, vehicles, all;
};

struct PipelineResult {
  std::vector<PlacementRecord> placements;
  std::size_t sightings = 0;  // given to the tracker
  std::size_t confirmed_tracks = 0;
  std::map<std::string, ErrorStats> placement_by_kind;  // "fixed", "phone", "fixed/person", ... and "all"
  std::size_t false_alarms = 0, false_alarms_tracked = 0;
  Scores scores;
  fusion::mot::MotSequence gt, result;  // world rows on the grid (frame k ↔ time (k − 1) / grid_rate_hz)
};

PipelineResult run_pipeline(const Scenario& scenario, const Simulation& simulation, const world::raycast::WorldRaycaster& world,
                            const DetectorErrorModel& model, const PipelineOptions& options = {});

// A few lines for people: objects, cameras, sightings, placement error per camera kind, scores.
std::string format_report(const Scenario& scenario, const Simulation& simulation, const PipelineResult& result);

} // namespace ave::fusion::crowd_sim
