#include "fusion/tracking/world_tracker.hpp"

#include "ave/base/core/error.hpp"
#include "ave/base/options/options_json.hpp"

#include "fusion/assignment/assignment.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace ave::fusion::tracking {

namespace {

constexpr double kNsPerS = 1e9;

bool is_person_label(const std::string& label) { return label == "person" || label == "pedestrian"; }

double seconds_between(std::int64_t later_ns, std::int64_t earlier_ns) {
  return static_cast<double>(later_ns - earlier_ns) / kNsPerS;
}

// For L2-normalised, non-negative descriptors (colour histograms) the dot product is in [0, 1].
double descriptor_distance(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size() || a.empty()) return std::numeric_limits<double>::quiet_NaN();
  double dot = 0;
  for (std::size_t i = 0; i < a.size(); ++i) dot += static_cast<double>(a[i]) * static_cast<double>(b[i]);
  return std::clamp(1.0 - dot, 0.0, 1.0);
}

// The closest member of the gallery (Deep SORT's nearest-neighbour appearance metric); NaN when
// either side has no descriptor.
double gallery_distance(const std::vector<std::vector<float>>& gallery, const std::vector<float>& descriptor) {
  double best = std::numeric_limits<double>::quiet_NaN();
  for (const auto& g : gallery) {
    const double d = descriptor_distance(g, descriptor);
    if (!std::isnan(d) && (std::isnan(best) || d < best)) best = d;
  }
  return best;
}

Eigen::Matrix3d floored_covariance(const Eigen::Matrix3d& cov, double min_sigma_m) {
  Eigen::Matrix3d c = cov;
  const double floor = min_sigma_m * min_sigma_m;
  c(0, 0) += floor;
  c(1, 1) += floor;
  return c;
}

std::string majority_label(const std::map<std::string, int>& counts, const std::string& fallback) {
  std::string best = fallback;
  int best_n = 0;
  for (const auto& [label, n] : counts)
    if (n > best_n) best = label, best_n = n;
  return best;
}

} // namespace

bool is_vehicle_label(const std::string& label) {
  static const char* const vehicles[] = {"car", "truck", "bus", "motorbike", "motorcycle", "bicycle", "van"};
  return std::any_of(std::begin(vehicles), std::end(vehicles), [&](const char* v) { return label == v; });
}

bool same_object_family(const std::string& a, const std::string& b) {
  if (a == b) return true;
  if (is_person_label(a) && is_person_label(b)) return true;
  return is_vehicle_label(a) && is_vehicle_label(b);
}

const char* to_string(TrackStatus status) {
  switch (status) {
  case TrackStatus::tentative: return "tentative";
  case TrackStatus::confirmed: return "confirmed";
  case TrackStatus::ended: return "ended";
  }
  return "?";
}

// ---- options ----------------------------------------------------------------------------------

void TrackerOptions::visit(base::options::Fields& f) {
  auto non_negative = [&](const char* key, double& v, std::string_view unit, std::string_view doc) {
    f.add(key, v, {.unit = unit, .min = 0, .doc = doc});
  };
  non_negative("person_accel_sigma_mps2", person_accel_sigma_mps2, "m/s²", "white-noise acceleration of people");
  non_negative("vehicle_accel_sigma_mps2", vehicle_accel_sigma_mps2, "m/s²", "white-noise acceleration of vehicles");
  non_negative("person_initial_speed_sigma_mps", person_initial_speed_sigma_mps, "m/s", "initial velocity σ of a person");
  non_negative("vehicle_initial_speed_sigma_mps", vehicle_initial_speed_sigma_mps, "m/s", "initial velocity σ of a vehicle");
  non_negative("min_position_sigma_m", min_position_sigma_m, "m", "smallest σ of a sighting's horizontal position");
  non_negative("gate_mahalanobis2", gate_mahalanobis2, "", "gate on the squared Mahalanobis distance (2 dof)");
  non_negative("gate_distance_m", gate_distance_m, "m", "no sighting further than this from the prediction joins");
  non_negative("appearance_weight", appearance_weight, "", "weight of the appearance distance in the cost");
  non_negative("appearance_gate", appearance_gate, "", "appearance distance above which a sighting never joins");
  f.add("appearance_gallery_size", appearance_gallery_size, {.doc = "descriptors kept per track"})
      .add("confirm_hits", confirm_hits, {.min = 1, .doc = "sightings that confirm a track"})
      .add("max_tentative_gap_s", max_tentative_gap_s,
           {.unit = "s", .min = 0, .doc = "gap that drops a tentative track", .above_min = true})
      .add("max_coast_s", max_coast_s, {.unit = "s", .min = 0, .doc = "a confirmed track ends after this without a sighting", .above_min = true});
  f.add("min_start_confidence", min_start_confidence, {.min = 0, .max = 1, .doc = "detector confidence below which no track starts"});
  non_negative("reid_max_gap_s", reid_max_gap_s, "s", "an ended track seen this recently may be revived");
  non_negative("reid_appearance_gate", reid_appearance_gate, "", "appearance distance within which it may");
  non_negative("person_max_speed_mps", person_max_speed_mps, "m/s", "fastest a person can have moved meanwhile");
  non_negative("vehicle_max_speed_mps", vehicle_max_speed_mps, "m/s", "fastest a vehicle can have moved meanwhile");
  f.add("forget_ended_after_s", forget_ended_after_s,
        {.unit = "s", .doc = "ended tracks are forgotten this long after their last sighting; negative: never"});
}

nlohmann::json TrackerOptions::to_json() const { return base::options::to_json(*this); }

TrackerOptions TrackerOptions::from_json(const nlohmann::json& j) { return from_json(j, TrackerOptions{}); }

TrackerOptions TrackerOptions::from_json(const nlohmann::json& j, const TrackerOptions& base) {
  TrackerOptions o = base;
  base::options::Fields fields;
  o.visit(fields);
  try {
    base::options::from_json(fields, j, "tracker options");
  } catch (const base::core::InputError& e) {
    throw std::invalid_argument(e.what());
  }
  return o;
}

// ---- tracker ----------------------------------------------------------------------------------

WorldTracker::WorldTracker(TrackerOptions options) : options_(std::move(options)) {}

void WorldTracker::expire(std::int64_t time_ns) {
  for (Track& t : tracks_) {
    if (t.status == TrackStatus::ended) continue;
    const double gap_s = seconds_between(time_ns, t.last_sighting_ns);
    if (t.status == TrackStatus::confirmed && gap_s > options_.max_coast_s) t.status = TrackStatus::ended;
  }
  // Tentative tracks that missed their chance are forgotten entirely: they never had an identity.
  std::erase_if(tracks_, [&](const Track& t) {
    const double gap_s = seconds_between(time_ns, t.last_sighting_ns);
    if (t.status == TrackStatus::tentative) return gap_s > options_.max_tentative_gap_s;
    return t.status == TrackStatus::ended && options_.forget_ended_after_s >= 0 && gap_s > options_.forget_ended_after_s;
  });
}

std::vector<SightingResult> WorldTracker::update(std::int64_t time_ns, std::span<const Sighting> sightings) {
  newly_confirmed_.clear();
  time_ns = std::max(time_ns, latest_ns_);
  latest_ns_ = time_ns;
  expire(time_ns);

  std::vector<std::size_t> live;
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (tracks_[i].status == TrackStatus::ended) continue;
    Track& t = tracks_[i];
    t.filter.predict(time_ns, is_vehicle_label(t.label) ? options_.vehicle_accel_sigma_mps2
                                                         : options_.person_accel_sigma_mps2);
    live.push_back(i);
  }

  std::vector<Eigen::Matrix3d> covs(sightings.size());
  for (std::size_t j = 0; j < sightings.size(); ++j)
    covs[j] = floored_covariance(sightings[j].cov_W_m2, options_.min_position_sigma_m);

  // Cost: the negative log-likelihood of the sighting under the track's prediction (so that a
  // vague, long-coasting track does not win over a sharp one just by being vague), plus the
  // appearance distance. Forbidden pairs stay infinite.
  constexpr double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(live.size()),
                                                   static_cast<Eigen::Index>(sightings.size()), inf);
  for (std::size_t r = 0; r < live.size(); ++r) {
    const Track& t = tracks_[live[r]];
    for (std::size_t c = 0; c < sightings.size(); ++c) {
      const Sighting& s = sightings[c];
      if (!same_object_family(t.label, s.label)) continue;
      const auto in = t.filter.innovation(s.p_W_m, covs[c]);
      if (in.mahalanobis2 > options_.gate_mahalanobis2 || in.residual_m.norm() > options_.gate_distance_m) continue;
      double pair_cost = in.mahalanobis2 + in.log_det;
      const double app = gallery_distance(t.gallery, s.appearance);
      if (!std::isnan(app)) {
        if (app > options_.appearance_gate) continue;
        pair_cost += options_.appearance_weight * app;
      }
      // Confirmed tracks are preferred over tentative ones for the same sighting (the matching
      // cascade of Deep SORT, as a cost offset).
      if (t.status == TrackStatus::tentative) pair_cost += 2.0;
      cost(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = pair_cost;
    }
  }
  // Shift so every admissible cost is non-negative (ln|S| can be negative for sharp tracks).
  double min_cost = 0;
  for (Eigen::Index i = 0; i < cost.size(); ++i)
    if (std::isfinite(cost.data()[i])) min_cost = std::min(min_cost, cost.data()[i]);
  for (Eigen::Index i = 0; i < cost.size(); ++i)
    if (std::isfinite(cost.data()[i])) cost.data()[i] -= min_cost;

  const std::vector<int> row_to_col = fusion::assignment::solve_min_cost_assignment(cost);

  std::vector<SightingResult> results(sightings.size());
  for (std::size_t c = 0; c < sightings.size(); ++c) results[c].handle = sightings[c].handle;
  std::vector<bool> used(sightings.size(), false);

  auto add_point = [&](Track& t, const Sighting& s) { append_sighting(t, s, time_ns); };

  for (std::size_t r = 0; r < live.size(); ++r) {
    const int c = row_to_col[r];
    if (c < 0 || !std::isfinite(cost(static_cast<Eigen::Index>(r), c))) continue;
    Track& t = tracks_[live[r]];
    const Sighting& s = sightings[static_cast<std::size_t>(c)];
    t.filter.update(s.p_W_m, covs[static_cast<std::size_t>(c)]);
    add_point(t, s);
    used[static_cast<std::size_t>(c)] = true;
    if (t.status == TrackStatus::tentative && t.hits >= options_.confirm_hits) {
      t.status = TrackStatus::confirmed;
      t.id = next_id_++;
      newly_confirmed_.push_back(t.id);
    }
    // The label follows the majority of its sightings (a car briefly called "truck" stays a car).
    t.label = majority_label(t.label_counts, t.label);
    results[static_cast<std::size_t>(c)].track_id = t.id;
  }

  revive_ended_tracks(time_ns, sightings, covs, used, results);

  for (std::size_t c = 0; c < sightings.size(); ++c) {
    if (used[c]) continue;
    const Sighting& s = sightings[c];
    if (s.confidence < options_.min_start_confidence) continue;
    const bool vehicle = is_vehicle_label(s.label);
    Track t{.id = 0,
            .label = s.label,
            .status = TrackStatus::tentative,
            .filter = GroundMotionFilter(time_ns, s.p_W_m, covs[c],
                                         vehicle ? options_.vehicle_initial_speed_sigma_mps
                                                 : options_.person_initial_speed_sigma_mps),
            .points = {},
            .gallery = {},
            .hits = 0,
            .last_sighting_ns = time_ns,
            .label_counts = {}};
    add_point(t, s);
    if (t.hits >= options_.confirm_hits) {
      t.status = TrackStatus::confirmed;
      t.id = next_id_++;
      newly_confirmed_.push_back(t.id);
    }
    results[c].track_id = t.id;
    results[c].started_track = true;
    tracks_.push_back(std::move(t));
  }
  return results;
}

void WorldTracker::append_sighting(Track& t, const Sighting& s, std::int64_t time_ns) const {
  TrackPoint p;
  p.time_ns = time_ns;
  p.source_id = s.source_id;
  p.handle = s.handle;
  p.confidence = s.confidence;
  p.sighting_W_m = s.p_W_m;
  p.filtered_W_m = t.filter.position_W_m();
  p.filtered_cov_W_m2 = t.filter.position_covariance_m2();
  p.velocity_W_mps = t.filter.velocity_W_mps();
  t.points.push_back(p);
  if (!s.appearance.empty()) {
    t.gallery.push_back(s.appearance);
    if (t.gallery.size() > options_.appearance_gallery_size) t.gallery.erase(t.gallery.begin());
  }
  t.hits += 1;
  t.last_sighting_ns = time_ns;
  t.label_counts[s.label] += 1;
}

void WorldTracker::revive_ended_tracks(std::int64_t time_ns, std::span<const Sighting> sightings,
                                       const std::vector<Eigen::Matrix3d>& covs, std::vector<bool>& used,
                                       std::vector<SightingResult>& results) {
  std::vector<std::size_t> ended, open;
  for (std::size_t i = 0; i < tracks_.size(); ++i)
    if (tracks_[i].status == TrackStatus::ended && !tracks_[i].gallery.empty() &&
        seconds_between(time_ns, tracks_[i].last_sighting_ns) <= options_.reid_max_gap_s)
      ended.push_back(i);
  for (std::size_t c = 0; c < sightings.size(); ++c)
    if (!used[c] && !sightings[c].appearance.empty()) open.push_back(c);
  if (ended.empty() || open.empty()) return;

  constexpr double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(ended.size()),
                                                   static_cast<Eigen::Index>(open.size()), inf);
  for (std::size_t r = 0; r < ended.size(); ++r) {
    const Track& t = tracks_[ended[r]];
    const double gap_s = seconds_between(time_ns, t.last_sighting_ns);
    const double max_speed = is_vehicle_label(t.label) ? options_.vehicle_max_speed_mps : options_.person_max_speed_mps;
    const Eigen::Vector3d last = t.points.back().filtered_W_m;
    const double last_sigma = std::sqrt(t.points.back().filtered_cov_W_m2.topLeftCorner<2, 2>().trace());
    for (std::size_t k = 0; k < open.size(); ++k) {
      const Sighting& s = sightings[open[k]];
      if (!same_object_family(t.label, s.label)) continue;
      const double sigma = std::sqrt(covs[open[k]].topLeftCorner<2, 2>().trace()) + last_sigma;
      if ((s.p_W_m - last).head<2>().norm() > max_speed * gap_s + 3.0 * sigma) continue;
      const double app = gallery_distance(t.gallery, s.appearance);
      if (std::isnan(app) || app > options_.reid_appearance_gate) continue;
      cost(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(k)) = app;
    }
  }
  const std::vector<int> row_to_col = fusion::assignment::solve_min_cost_assignment(cost);
  for (std::size_t r = 0; r < ended.size(); ++r) {
    const int k = row_to_col[r];
    if (k < 0 || !std::isfinite(cost(static_cast<Eigen::Index>(r), k))) continue;
    Track& t = tracks_[ended[r]];
    const std::size_t c = open[static_cast<std::size_t>(k)];
    const Sighting& s = sightings[c];
    t.filter = GroundMotionFilter(time_ns, s.p_W_m, covs[c],
                                  is_vehicle_label(s.label) ? options_.vehicle_initial_speed_sigma_mps
                                                            : options_.person_initial_speed_sigma_mps);
    t.status = TrackStatus::confirmed;
    append_sighting(t, s, time_ns);
    used[c] = true;
    results[c].track_id = t.id;
    results[c].reidentified = true;
  }
}

std::vector<const Track*> WorldTracker::confirmed_tracks() const {
  std::vector<const Track*> out;
  for (const Track& t : tracks_)
    if (t.id != 0) out.push_back(&t);
  std::sort(out.begin(), out.end(), [](const Track* a, const Track* b) { return a->id < b->id; });
  return out;
}

const Track* WorldTracker::track(std::int64_t id) const {
  for (const Track& t : tracks_)
    if (t.id == id) return &t;
  return nullptr;
}

} // namespace ave::fusion::tracking
