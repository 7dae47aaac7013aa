#include "fusion/crowd_sim/pipeline.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ave::fusion::crowd_sim {
namespace {

// Nearest-rank quantile of sorted values.
double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double rank = std::ceil(q * static_cast<double>(sorted.size()));
  const std::size_t i = static_cast<std::size_t>(std::clamp(rank, 1.0, static_cast<double>(sorted.size()))) - 1;
  return sorted[i];
}

ErrorStats summarise(const std::vector<const PlacementRecord*>& recs) {
  ErrorStats s;
  std::vector<double> errors, sighting_errors;
  std::size_t no_hit = 0, wall = 0, range = 0, invalid = 0, inconsistent = 0;
  for (const PlacementRecord* r : recs) {
    ++s.detections;
    if (r->tracked) {
      ++s.tracked;
      sighting_errors.push_back(r->sighting_error_m);
    }
    switch (r->status) {
      case fusion::placement::PlacementStatus::placed:
        ++s.placed;
        errors.push_back(r->error_m);
        if (r->range == fusion::placement::RangeConsistency::inconsistent) ++inconsistent;
        break;
      case fusion::placement::PlacementStatus::no_hit: ++no_hit; break;
      case fusion::placement::PlacementStatus::wall_hit: ++wall; break;
      case fusion::placement::PlacementStatus::out_of_range: ++range; break;
      case fusion::placement::PlacementStatus::invalid_input: ++invalid; break;
    }
  }
  std::sort(errors.begin(), errors.end());
  s.median_m = quantile(errors, 0.5);
  s.p95_m = quantile(errors, 0.95);
  std::sort(sighting_errors.begin(), sighting_errors.end());
  s.sighting_median_m = quantile(sighting_errors, 0.5);
  s.sighting_p95_m = quantile(sighting_errors, 0.95);
  double sum = 0;
  for (double e : errors) sum += e;
  s.mean_m = errors.empty() ? std::numeric_limits<double>::quiet_NaN() : sum / static_cast<double>(errors.size());
  const double n = static_cast<double>(std::max<std::size_t>(s.detections, 1));
  s.no_hit_fraction = static_cast<double>(no_hit) / n;
  s.wall_hit_fraction = static_cast<double>(wall) / n;
  s.out_of_range_fraction = static_cast<double>(range) / n;
  s.invalid_fraction = static_cast<double>(invalid) / n;
  s.range_inconsistent_fraction = static_cast<double>(inconsistent) / static_cast<double>(std::max<std::size_t>(s.placed, 1));
  return s;
}

fusion::mot::MotRow world_row(int frame, int id, const Eigen::Vector3d& p) {
  fusion::mot::MotRow r;
  r.frame = frame;
  r.id = id;
  r.conf = 1.0;
  r.x_m = p.x();
  r.y_m = p.y();
  r.z_m = p.z();
  r.has_world = true;
  return r;
}

} // namespace

fusion::tracking::TrackerOptions default_tracker_options() {
  fusion::tracking::TrackerOptions o;
  o.confirm_hits = 3;
  o.max_tentative_gap_s = 1.0;
  o.max_coast_s = 3.0;
  o.min_position_sigma_m = 0.3;
  return o;
}

PipelineResult run_pipeline(const Scenario& scenario, const Simulation& simulation, const world::raycast::WorldRaycaster& world,
                            const DetectorErrorModel& model, const PipelineOptions& options) {
  PipelineResult out;
  fusion::tracking::WorldTracker tracker(options.tracker);
  std::int64_t handle = 0;
  for (const SimFrame& f : simulation.frames) {
    const SimCamera& cam = scenario.cameras[static_cast<std::size_t>(f.camera)];
    const double t_s = static_cast<double>(f.time_ns) * 1e-9;
    std::vector<fusion::tracking::Sighting> sightings;
    for (const SimDetection& d : f.detections) {
      const fusion::placement::Placement pl = fusion::placement::place(cam.intrinsics, f.estimated_pose_W_C, f.pose_covariance,
                                                       d.detection.box, d.detection.label, world, options.placement);
      PlacementRecord rec;
      rec.camera = f.camera;
      rec.kind = cam.kind;
      rec.truth_object = d.truth_object;
      rec.status = pl.status;
      rec.range = pl.range_consistent;
      if (d.truth_object >= 0) {
        const SimObject& ob = scenario.objects[static_cast<std::size_t>(d.truth_object)];
        rec.truth_class = ob.cls;
        if (pl.status == fusion::placement::PlacementStatus::placed && pl.p_W_m)
          rec.error_m = (pl.p_W_m->head<2>() - ob.state_at(t_s).foot_W_m.head<2>()).norm();
      } else {
        rec.truth_class = d.detection.label == "car" ? ObjectClass::car : ObjectClass::person;
      }
      bool usable = pl.status == fusion::placement::PlacementStatus::placed && pl.p_W_m && pl.covariance_valid &&
                          pl.covariance_m2.allFinite() &&
                          !(options.drop_range_inconsistent && pl.range_consistent == fusion::placement::RangeConsistency::inconsistent);
      if (usable && options.max_sighting_sigma_m > 0) {
        const Eigen::Matrix2d h = pl.covariance_m2.topLeftCorner<2, 2>();
        const double largest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(h).eigenvalues().maxCoeff();
        if (!(std::sqrt(std::max(largest, 0.0)) <= options.max_sighting_sigma_m)) usable = false;
      }
      if (usable) {
        fusion::tracking::Sighting s;
        s.label = d.detection.label;
        s.p_W_m = *pl.p_W_m;
        s.cov_W_m2 = pl.covariance_m2;
        // Placement already moved a vehicle from its nearest edge to its centre (HeightPrior).
        if (!fusion::tracking::is_vehicle_label(s.label)) {
          s.cov_W_m2(0, 0) += options.person_extent_sigma_m * options.person_extent_sigma_m;
          s.cov_W_m2(1, 1) += options.person_extent_sigma_m * options.person_extent_sigma_m;
        }
        s.appearance = d.appearance;
        s.confidence = d.detection.confidence;
        s.source_id = cam.id;
        s.handle = handle;
        rec.tracked = true;
        if (d.truth_object >= 0)
          rec.sighting_error_m = (s.p_W_m.head<2>() - scenario.objects[static_cast<std::size_t>(d.truth_object)]
                                                          .state_at(t_s)
                                                          .foot_W_m.head<2>())
                                     .norm();
        sightings.push_back(std::move(s));
        ++out.sightings;
      }
      if (d.truth_object < 0) {
        ++out.false_alarms;
        out.false_alarms_tracked += rec.tracked ? 1 : 0;
      }
      out.placements.push_back(rec);
      ++handle;
    }
    tracker.update(f.time_ns, sightings);
  }

  // Placement statistics by camera kind and class (true detections only).
  std::map<std::string, std::vector<const PlacementRecord*>> groups;
  for (const PlacementRecord& r : out.placements) {
    if (r.truth_object < 0) continue;
    const std::string kind = to_string(r.kind);
    const std::string cls = label_of(r.truth_class);
    groups[kind].push_back(&r);
    groups[kind + "/" + cls].push_back(&r);
    groups["all"].push_back(&r);
  }
  for (const auto& [key, recs] : groups) out.placement_by_kind[key] = summarise(recs);

  // Ground truth and results on the common grid.
  const int frames = static_cast<int>(std::floor(scenario.options.duration_s * options.grid_rate_hz));
  std::vector<bool> gt_is_car;
  for (int k = 0; k < frames; ++k) {
    const double t_s = k / options.grid_rate_hz;
    std::vector<world::camera::CameraPose> poses;
    for (const SimCamera& cam : scenario.cameras) poses.push_back(cam.true_pose_at(t_s));
    for (const SimObject& ob : scenario.objects) {
      const ObjectState st = ob.state_at(t_s);
      bool seen = false;
      for (std::size_t c = 0; c < scenario.cameras.size() && !seen; ++c)
        seen = object_visibility(ob, st, scenario.cameras[c], poses[c], world, model).detectable;
      if (!seen) continue;
      out.gt.rows.push_back(world_row(k + 1, ob.id + 1, st.foot_W_m));
      gt_is_car.push_back(ob.cls == ObjectClass::car);
    }
  }
  out.gt.source = "crowd_sim ground truth";
  out.result.source = "crowd_sim world tracks";
  std::vector<bool> res_is_car;
  const auto confirmed = tracker.confirmed_tracks();
  out.confirmed_tracks = confirmed.size();
  const auto hold_ns = static_cast<std::int64_t>(std::llround(options.hold_s * 1e9));
  for (const fusion::tracking::Track* t : confirmed) {
    if (t->points.empty()) continue;
    const bool car = fusion::tracking::is_vehicle_label(t->label);
    for (int k = 0; k < frames; ++k) {
      const auto t_ns = static_cast<std::int64_t>(std::llround(k / options.grid_rate_hz * 1e9));
      auto it = std::upper_bound(t->points.begin(), t->points.end(), t_ns,
                                 [](std::int64_t v, const fusion::tracking::TrackPoint& p) { return v < p.time_ns; });
      if (it == t->points.begin()) continue;
      const fusion::tracking::TrackPoint& p = *std::prev(it);
      if (t_ns - p.time_ns > hold_ns) continue;
      const double dt = static_cast<double>(t_ns - p.time_ns) * 1e-9;
      out.result.rows.push_back(world_row(k + 1, static_cast<int>(t->id), p.filtered_W_m + dt * p.velocity_W_mps));
      res_is_car.push_back(car);
    }
  }

  fusion::mot::EvalOptions eo;
  eo.mode = fusion::mot::MatchMode::world;
  eo.threshold = options.match_threshold_m;
  eo.first_frame = 1;
  eo.last_frame = std::max(frames, 1);
  auto subset = [](const fusion::mot::MotSequence& s, const std::vector<bool>& is_car, int want) {
    fusion::mot::MotSequence o;
    o.source = s.source;
    for (std::size_t i = 0; i < s.rows.size(); ++i)
      if (want < 0 || static_cast<int>(is_car[i]) == want) o.rows.push_back(s.rows[i]);
    return o;
  };
  out.scores.all = fusion::mot::evaluate_mot(out.gt, out.result, eo);
  out.scores.people = fusion::mot::evaluate_mot(subset(out.gt, gt_is_car, 0), subset(out.result, res_is_car, 0), eo);
  out.scores.vehicles = fusion::mot::evaluate_mot(subset(out.gt, gt_is_car, 1), subset(out.result, res_is_car, 1), eo);
  return out;
}

std::string format_report(const Scenario& scenario, const Simulation& simulation, const PipelineResult& r) {
  int people = 0, cars = 0, fixed = 0, phones = 0;
  for (const SimObject& o : scenario.objects) (o.cls == ObjectClass::car ? cars : people) += 1;
  for (const SimCamera& c : scenario.cameras) (c.kind == CameraKind::phone ? phones : fixed) += 1;
  std::size_t detectable = 0, detected = 0, fa = 0;
  for (const SimFrame& f : simulation.frames) {
    detectable += static_cast<std::size_t>(f.detectable);
    detected += static_cast<std::size_t>(f.detected);
    fa += static_cast<std::size_t>(f.false_alarms_emitted);
  }
  std::string s;
  s += fmt::format("objects {} ({} people, {} cars), cameras {} ({} fixed, {} phone), frames {}, {:.0f} s\n",
                   scenario.objects.size(), people, cars, scenario.cameras.size(), fixed, phones, simulation.frames.size(),
                   scenario.options.duration_s);
  s += fmt::format("detections: {} detectable, {} detected, {} false alarms; sightings tracked {} ({} false alarms); "
                   "confirmed tracks {}\n",
                   detectable, detected, fa, r.sightings, r.false_alarms_tracked, r.confirmed_tracks);
  s += "placement of true detections: |placed - true foot| horizontal, m; tracked: the sightings given to the tracker\n";
  s += fmt::format("{:<13} {:>6} {:>6} {:>7} {:>7} {:>7} {:>6} {:>6} {:>8} {:>6} {:>7} {:>7}\n", "camera/class", "dets",
                   "placed", "median", "p95", "mean", "no_hit", "wall", "rng_inc", "tracked", "t_med", "t_p95");
  for (const auto& [key, e] : r.placement_by_kind)
    s += fmt::format("{:<13} {:>6} {:>6} {:>7.2f} {:>7.2f} {:>7.2f} {:>5.1f}% {:>5.1f}% {:>7.1f}% {:>6} {:>7.2f} {:>7.2f}\n", key,
                     e.detections, e.placed, e.median_m, e.p95_m, e.mean_m, 100 * e.no_hit_fraction,
                     100 * e.wall_hit_fraction, 100 * e.range_inconsistent_fraction, e.tracked, e.sighting_median_m,
                     e.sighting_p95_m);
  s += fmt::format("{:<10} {:>7} {:>7} {:>7} {:>7} {:>6} {:>6} {:>5} {:>7} {:>7}\n", "world 1 m", "MOTA", "MOTP_m", "IDF1",
                   "recall", "FP", "FN", "IDSW", "GT", "GT ids");
  auto row = [&](const char* name, const fusion::mot::MotMetrics& m) {
    s += fmt::format("{:<10} {:>6.1f}% {:>7.3f} {:>6.1f}% {:>6.1f}% {:>6} {:>6} {:>5} {:>7} {:>7}\n", name, 100 * m.mota,
                     m.motp, 100 * m.idf1, 100 * m.recall, m.false_positives, m.false_negatives, m.id_switches, m.gt_boxes,
                     m.gt_ids);
  };
  row("people", r.scores.people);
  row("vehicles", r.scores.vehicles);
  row("all", r.scores.all);
  return s;
}

} // namespace ave::fusion::crowd_sim
