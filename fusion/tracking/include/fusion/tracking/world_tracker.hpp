#pragma once
// Links placed sightings of people and vehicles, from any number of cameras and devices, into
// tracks in the world frame W. Each track has a ground motion filter (Kalman, constant velocity),
// sightings are assigned to tracks by a gated minimum-cost assignment (Hungarian) whose cost
// combines the motion likelihood with an appearance distance, and a track keeps a small gallery
// of appearance descriptors so that a person seen again minutes later, from another viewpoint,
// is recognised when motion alone can no longer tell.
#include "ave/base/options/options.hpp"
#include "fusion/tracking/motion_filter.hpp"

#include <Eigen/Core>

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ave::fusion::tracking {

// One detection placed in the world (fusion/placement), ready for tracking.
struct Sighting {
  std::string label;                 // "person", "car", ... (classes of one family may share tracks)
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_W_m2 = Eigen::Matrix3d::Identity();  // placement uncertainty, m^2
  std::vector<float> appearance;     // L2-normalised descriptor; empty when none
  double confidence = 1;             // detector confidence in [0, 1]
  std::int64_t source_id = 0;        // camera or device that saw it
  std::int64_t handle = 0;           // caller's reference (detection id, row index), echoed back
};

struct TrackerOptions {
  // Motion: white-noise acceleration, m/s^2, per family; the initial velocity uncertainty, m/s.
  double person_accel_sigma_mps2 = 1.5;
  double vehicle_accel_sigma_mps2 = 4.0;
  double person_initial_speed_sigma_mps = 1.5;
  double vehicle_initial_speed_sigma_mps = 8.0;
  // Smallest standard deviation of a sighting's horizontal position, m (placement can be optimistic).
  double min_position_sigma_m = 0.15;
  // Gate on the squared Mahalanobis distance (chi-square, 2 dof; 13.8 is 99.9 %).
  double gate_mahalanobis2 = 13.8;
  // And on plain distance, m: no sighting further than this from the prediction joins a track.
  double gate_distance_m = 25.0;
  // Appearance: weight of the distance in [0, 1] in the cost, and the distance above which a
  // sighting never joins a track whose gallery it does not resemble (only when both have descriptors).
  double appearance_weight = 6.0;
  double appearance_gate = 0.75;
  std::size_t appearance_gallery_size = 30;
  // Lifecycle: a track is confirmed after this many sightings, each within max_tentative_gap_s
  // of the previous; a tentative track is dropped after a gap longer than that; a confirmed
  // track is ended after max_coast_s without a sighting.
  int confirm_hits = 3;
  double max_tentative_gap_s = 0.5;
  double max_coast_s = 8.0;
  // Sightings below this detector confidence never start a track (they may still extend one).
  double min_start_confidence = 0.4;
  // Re-identification: a sighting no live track takes may revive an ended track seen up to
  // reid_max_gap_s ago when its appearance is within reid_appearance_gate of the track's gallery
  // and the object could have covered the distance (max speed per family, m/s, plus 3 sigma).
  double reid_max_gap_s = 600.0;
  double reid_appearance_gate = 0.3;
  double person_max_speed_mps = 3.0;
  double vehicle_max_speed_mps = 40.0;
  // Ended tracks are forgotten this long after their last sighting, seconds (a long-running
  // daemon keeps its memory bounded; they can no longer be revived after reid_max_gap_s anyway).
  // Negative: kept for ever (offline runs that read every track at the end).
  double forget_ended_after_s = -1.0;

  // The one list of the members (ave/base/options): keys, units, ranges; it drives the JSON
  // below and docs/CONFIG.md's table.
  void visit(base::options::Fields& f);
  nlohmann::json to_json() const;
  // Unknown keys, values of the wrong type and values out of range are rejected
  // (std::invalid_argument naming the key); missing keys keep `base`'s.
  static TrackerOptions from_json(const nlohmann::json& j, const TrackerOptions& base);
  static TrackerOptions from_json(const nlohmann::json& j);
};

enum class TrackStatus { tentative, confirmed, ended };
const char* to_string(TrackStatus status);

// One point of a track's history: the sighting that updated it and the filtered state after it.
struct TrackPoint {
  std::int64_t time_ns = 0;
  std::int64_t source_id = 0;
  std::int64_t handle = 0;
  double confidence = 0;
  Eigen::Vector3d sighting_W_m = Eigen::Vector3d::Zero();  // where the sighting was placed
  Eigen::Vector3d filtered_W_m = Eigen::Vector3d::Zero();  // the track's estimate after it
  Eigen::Matrix3d filtered_cov_W_m2 = Eigen::Matrix3d::Zero();
  Eigen::Vector3d velocity_W_mps = Eigen::Vector3d::Zero();
};

struct Track {
  std::int64_t id = 0;      // stable; 1, 2, ... in order of confirmation; 0 while tentative
  std::string label;        // the most frequent label of its sightings
  TrackStatus status = TrackStatus::tentative;
  GroundMotionFilter filter;
  std::vector<TrackPoint> points;
  std::vector<std::vector<float>> gallery;  // recent appearance descriptors
  int hits = 0;
  std::int64_t last_sighting_ns = 0;
  std::map<std::string, int> label_counts;  // sightings per label
};

// What one update did with each sighting, in input order.
struct SightingResult {
  std::int64_t handle = 0;
  std::int64_t track_id = 0;    // 0: not (yet) part of a confirmed track
  bool started_track = false;   // it began a new tentative track
  bool reidentified = false;    // it revived an ended track by appearance
};

// The tracker proper. Deterministic: the same sightings in the same order give the same tracks.
class WorldTracker {
public:
  explicit WorldTracker(TrackerOptions options = {});

  // Sightings taken at time_ns (one frame of one camera). Times must not go backwards by more
  // than a frame's jitter; an earlier time is treated as the latest time seen.
  std::vector<SightingResult> update(std::int64_t time_ns, std::span<const Sighting> sightings);

  // Ends every track that has coasted past max_coast_s at time_ns (update() does this itself).
  void expire(std::int64_t time_ns);

  // Every track confirmed and not yet forgotten (ended ones included), by id. The pointers are
  // valid until the next update() or expire().
  std::vector<const Track*> confirmed_tracks() const;
  // Tracks confirmed by the last update() call: their earlier (tentative) points are now known
  // to belong to a track, which a live consumer may want to publish.
  const std::vector<std::int64_t>& newly_confirmed() const { return newly_confirmed_; }
  const Track* track(std::int64_t id) const;
  const TrackerOptions& options() const { return options_; }

private:
  void append_sighting(Track& track, const Sighting& sighting, std::int64_t time_ns) const;
  void revive_ended_tracks(std::int64_t time_ns, std::span<const Sighting> sightings,
                           const std::vector<Eigen::Matrix3d>& covs, std::vector<bool>& used,
                           std::vector<SightingResult>& results);

  TrackerOptions options_;
  std::vector<Track> tracks_;
  std::int64_t next_id_ = 1;
  std::int64_t latest_ns_ = 0;
  std::vector<std::int64_t> newly_confirmed_;
};

// True for labels that may share a track: people ("person", "pedestrian") or road vehicles
// ("car", "truck", "bus", "motorbike", "motorcycle", "bicycle", "van").
bool same_object_family(const std::string& a, const std::string& b);
bool is_vehicle_label(const std::string& label);

} // namespace ave::fusion::tracking
