#include "ingest/detection_stage/detection_stage.hpp"

#include "ave/base/core/error.hpp"
#include "ave/perception/detect/appearance.hpp"
#include "ave/perception/detect/detector.hpp"
#include "ingest/store/store.hpp"
#include "ave/world/files/world_cache.hpp"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

namespace ave::ingest::detection_stage {
namespace {

using nlohmann::json;

json matrix_json(const Eigen::Matrix3d& m) {
  json a = json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a.push_back(m(r, c));
  return a;
}
json vector_json(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

// The schema's names for where a point stands (STORE.md: "terrain"|"roof"|"ground_plane").
std::string surface_name(const fusion::placement::Placement& p) {
  if (!p.hit) return "";
  switch (p.hit->kind) {
    case world::raycast::SurfaceKind::terrain: return "terrain";
    case world::raycast::SurfaceKind::ground_plane: return "ground_plane";
    case world::raycast::SurfaceKind::building_roof: return "roof";
    case world::raycast::SurfaceKind::building_wall: return "wall";
    case world::raycast::SurfaceKind::building_floor: return "floor";
  }
  return "";
}

struct PlacedDetection {
  perception::detect::Detection detection;
  fusion::placement::Placement placement;
  std::vector<float> appearance;
};

struct Job {
  std::uint64_t seq = 0;
  ingest::pipeline::PosedFrameEvent event;
};

struct Result {
  bool skipped = false;
  bool error = false;
  ingest::pipeline::PosedFrameEvent event;
  std::vector<PlacedDetection> items;
};

// What a track point needs from the sighting that made it, kept until the point is written.
struct SightingInfo {
  std::optional<std::int64_t> detection_id;
  std::int64_t world_id = 0;
  std::int64_t host_ns = 0;
  std::optional<std::int64_t> utc_ns;
  std::optional<std::int64_t> device_id;
  std::string surface;
  std::string range_check;
  std::int64_t time_ns = 0;  // the tracker's time
};

} // namespace

// The daemon runs for days: ended tracks are forgotten once they can no longer be revived
// (their points are in the store already), unless the configuration says otherwise.
namespace {
fusion::tracking::TrackerOptions bounded_memory(fusion::tracking::TrackerOptions options) {
  if (options.forget_ended_after_s < 0) options.forget_ended_after_s = options.reid_max_gap_s;
  return options;
}
} // namespace

struct DetectionStage::Impl {
  DetectionStageOptions options;
  std::shared_ptr<const world::raycast::WorldRaycaster> world;
  std::vector<perception::detect::Detector> detectors;  // one per worker
  std::string description;
  ingest::store::Store store;
  fusion::tracking::WorldTracker tracker;

  std::mutex mutex;
  std::condition_variable job_ready, space_free, result_ready;
  std::deque<Job> queue;
  std::map<std::uint64_t, Result> done;  // the reorder buffer, by sequence number
  std::uint64_t next_seq = 0;            // assigned by on_posed_frame
  std::uint64_t next_write = 0;          // the writer's next sequence number
  std::size_t workers_alive = 0;
  bool stopping = false;
  bool stopped = false;
  std::mutex stop_mutex;  // serialises stop() callers

  std::vector<std::thread> workers;
  std::thread writer;

  // Counters
  std::atomic<std::uint64_t> frames_received{0}, frames_detected{0}, frames_skipped{0}, frame_errors{0};
  std::atomic<std::uint64_t> detections{0}, placed{0}, untracked_range_inconsistent{0}, no_hit{0}, wall_hit{0}, out_of_range{0}, invalid_input{0};
  std::atomic<std::uint64_t> tracks_confirmed{0}, track_points{0}, write_errors{0};

  // Writer-thread state
  std::int64_t next_handle = 1;
  std::map<std::int64_t, SightingInfo> sightings;        // by tracker handle
  std::map<std::int64_t, std::int64_t> track_rows;       // tracker id -> tracks row id
  std::map<std::int64_t, std::size_t> points_written;    // tracker id -> points stored
  std::set<std::int64_t> retry_tracks;                   // tracks whose points a failed write left out
  std::map<std::string, std::optional<std::int64_t>, std::less<>> device_ids;

  Impl(DetectionStageOptions o, std::shared_ptr<const world::raycast::WorldRaycaster> w)
      : options(std::move(o)), world(std::move(w)), store(ingest::store::Store::open(options.database, {ingest::store::OpenMode::read_write})),
        tracker(bounded_memory(options.tracker)) {}

  void work(std::size_t index);
  Result detect_frame(perception::detect::Detector& detector, const ingest::pipeline::PosedFrameEvent& event);
  void write_loop();
  void write_frame(const Result& result);
  std::optional<std::int64_t> device_id_of(const ingest::pipeline::PosedFrameEvent& event);
  void prune_sightings(std::int64_t now_ns);
};

std::shared_ptr<const world::raycast::WorldRaycaster> make_world_raycaster(const std::optional<std::filesystem::path>& world_cache) {
  if (world_cache) {
    const auto model = world::files::read_world_cache(*world_cache);
    auto raycaster = std::make_shared<const world::raycast::WorldRaycaster>(model);
    spdlog::info("detection: placing on the world of {} ({} triangles)", world_cache->string(), raycaster->stats().triangles);
    if (raycaster->stats().triangles == 0)
      spdlog::warn("detection: the world of {} has no triangles: no detection will be placed", world_cache->string());
    return raycaster;
  }
  spdlog::warn("detection: no world cache configured: detections are placed on the ground plane z = 0 of W");
  return std::make_shared<const world::raycast::WorldRaycaster>(world::raycast::WorldRaycaster::ground_plane(0.0));
}

DetectionStage::DetectionStage(DetectionStageOptions options, std::shared_ptr<const world::raycast::WorldRaycaster> world) {
  if (!world) throw std::invalid_argument("DetectionStage: a world raycaster is required");
  if (options.workers < 1 || options.workers > DetectionStageOptions::kMaxWorkers)
    throw base::core::InputError("detection.workers", fmt::format("{} is out of range [1, {}]", options.workers, DetectionStageOptions::kMaxWorkers));
  if (options.queue_capacity < 1 || options.queue_capacity > DetectionStageOptions::kMaxQueue)
    throw base::core::InputError("detection.queue_capacity",
                     fmt::format("{} is out of range [1, {}]", options.queue_capacity, DetectionStageOptions::kMaxQueue));
  perception::detect::validate(options.detector, "detection");
  impl_ = std::make_unique<Impl>(std::move(options), std::move(world));
  Impl& s = *impl_;
  for (std::size_t i = 0; i < s.options.workers; ++i) s.detectors.emplace_back(s.options.detector);
  s.description = s.detectors.front().description();
  spdlog::info("detection: {} worker(s), queue {} ({}), detector {}, writing {}", s.options.workers, s.options.queue_capacity,
               s.options.mode == QueueMode::live ? "live: skips the oldest frame when full" : "blocking", s.description,
               s.options.database.string());
  s.workers_alive = s.options.workers;
  s.writer = std::thread([&s] { s.write_loop(); });
  for (std::size_t i = 0; i < s.options.workers; ++i) s.workers.emplace_back([&s, i] { s.work(i); });
}

DetectionStage::~DetectionStage() {
  if (impl_) stop();
}

const std::string& DetectionStage::detector_description() const { return impl_->description; }
const DetectionStageOptions& DetectionStage::options() const { return impl_->options; }

void DetectionStage::on_posed_frame(const ingest::pipeline::PosedFrameEvent& frame) {
  Impl& s = *impl_;
  std::unique_lock lock(s.mutex);
  if (s.stopping) return;
  ++s.frames_received;
  if (s.options.mode == QueueMode::blocking) {
    s.space_free.wait(lock, [&] { return s.queue.size() < s.options.queue_capacity || s.stopping; });
    if (s.stopping) {
      // stop() came while we waited: the frame still needs its slot, as a skipped one.
      s.done[s.next_seq++].skipped = true;
      ++s.frames_skipped;
      s.result_ready.notify_all();
      return;
    }
  } else if (s.queue.size() >= s.options.queue_capacity) {
    // Live freshness: the oldest waiting frame is the least useful one.
    s.done[s.queue.front().seq].skipped = true;
    s.queue.pop_front();
    ++s.frames_skipped;
    s.result_ready.notify_all();
  }
  s.queue.push_back(Job{s.next_seq++, frame});
  s.job_ready.notify_one();
}

void DetectionStage::stop() {
  Impl& s = *impl_;
  std::lock_guard stop_lock(s.stop_mutex);
  {
    std::lock_guard lock(s.mutex);
    if (s.stopped) return;
    s.stopping = true;
    if (s.options.mode == QueueMode::live) {
      for (const Job& j : s.queue) s.done[j.seq].skipped = true;
      s.frames_skipped += s.queue.size();
      s.queue.clear();
    }
    s.job_ready.notify_all();
    s.space_free.notify_all();
    s.result_ready.notify_all();
  }
  for (auto& t : s.workers) t.join();
  s.writer.join();
  std::lock_guard lock(s.mutex);
  s.stopped = true;
}

DetectionCounters DetectionStage::counters() const {
  const Impl& s = *impl_;
  DetectionCounters c;
  c.frames_received = s.frames_received.load();
  c.frames_detected = s.frames_detected.load();
  c.frames_skipped = s.frames_skipped.load();
  c.frame_errors = s.frame_errors.load();
  c.detections = s.detections.load();
  c.placed = s.placed.load();
  c.untracked_range_inconsistent = s.untracked_range_inconsistent.load();
  c.no_hit = s.no_hit.load();
  c.wall_hit = s.wall_hit.load();
  c.out_of_range = s.out_of_range.load();
  c.invalid_input = s.invalid_input.load();
  c.tracks_confirmed = s.tracks_confirmed.load();
  c.track_points = s.track_points.load();
  c.write_errors = s.write_errors.load();
  return c;
}

std::string summary(const DetectionCounters& c) {
  return fmt::format("frames {} received, {} detected, {} skipped, {} errors; {} detections ({} placed, {} not placed: "
                     "{} no hit, {} wall, {} out of range, {} invalid; {} placed but range-inconsistent, not tracked); {} tracks, {} track points; {} write errors",
                     c.frames_received, c.frames_detected, c.frames_skipped, c.frame_errors, c.detections, c.placed,
                     c.not_placed(), c.no_hit, c.wall_hit, c.out_of_range, c.invalid_input, c.untracked_range_inconsistent, c.tracks_confirmed,
                     c.track_points, c.write_errors);
}

// ---- workers ------------------------------------------------------------------------------

void DetectionStage::Impl::work(std::size_t index) {
  perception::detect::Detector& detector = detectors[index];
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex);
      job_ready.wait(lock, [&] { return !queue.empty() || stopping; });
      if (queue.empty()) break;  // stopping, nothing left
      job = std::move(queue.front());
      queue.pop_front();
      space_free.notify_one();
    }
    Result r = detect_frame(detector, job.event);
    r.event = std::move(job.event);
    std::lock_guard lock(mutex);
    done[job.seq] = std::move(r);
    result_ready.notify_all();
  }
  std::lock_guard lock(mutex);
  --workers_alive;
  result_ready.notify_all();
}

Result DetectionStage::Impl::detect_frame(perception::detect::Detector& detector, const ingest::pipeline::PosedFrameEvent& e) {
  Result r;
  cv::Mat image;
  try {
    image = cv::imread(e.image_path.string(), cv::IMREAD_COLOR);
  } catch (const cv::Exception& ex) {
    spdlog::warn("detection: cannot decode image {} (frame {}): {}", e.image_path.string(), e.frame_id, ex.what());
  }
  if (image.empty()) {
    spdlog::warn("detection: cannot read image {} (frame {} of device '{}'): skipped", e.image_path.string(), e.frame_id, e.device);
    ++frame_errors;
    r.error = true;
    return r;
  }
  std::vector<perception::detect::Detection> found;
  try {
    found = detector.detect(image);
  } catch (const std::exception& ex) {
    spdlog::warn("detection: detector failed on {} (frame {}): {}", e.image_path.string(), e.frame_id, ex.what());
    ++frame_errors;
    r.error = true;
    return r;
  }
  ++frames_detected;

  world::camera::CameraIntrinsics intrinsics;
  intrinsics.width_px = image.cols;
  intrinsics.height_px = image.rows;
  intrinsics.fx_px = e.fx_px;
  intrinsics.fy_px = e.fy_px;
  intrinsics.cx_px = e.cx_px;
  intrinsics.cy_px = e.cy_px;
  world::camera::CameraPose pose;
  pose.q_W_C = Eigen::Quaterniond(e.q_W_C[0], e.q_W_C[1], e.q_W_C[2], e.q_W_C[3]);
  const bool pose_ok = std::isfinite(pose.q_W_C.norm()) && pose.q_W_C.norm() > 1e-9 && e.fx_px > 0 && e.fy_px > 0 &&
                       std::isfinite(e.fx_px) && std::isfinite(e.fy_px);
  if (pose_ok) pose.q_W_C.normalize();
  pose.p_W_m = Eigen::Vector3d(e.p_W_m[0], e.p_W_m[1], e.p_W_m[2]);
  const Eigen::Matrix<double, 6, 6> cov = Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(e.covariance.data());

  r.items.reserve(found.size());
  for (auto& d : found) {
    PlacedDetection p;
    try {
      p.appearance = perception::detect::appearance_descriptor(image, d.box);
    } catch (const std::exception& ex) {
      spdlog::debug("detection: no appearance for a box in {}: {}", e.image_path.string(), ex.what());
    }
    if (pose_ok) {
      try {
        p.placement = fusion::placement::place(intrinsics, pose, cov, d.box, d.label, *world, options.placement);
      } catch (const std::exception& ex) {
        // place() reports bad input itself; this is a guard, never expected.
        spdlog::warn("detection: placement failed for a box in {}: {}", e.image_path.string(), ex.what());
        p.placement = fusion::placement::Placement{};
      }
    }
    switch (p.placement.status) {
      case fusion::placement::PlacementStatus::placed: ++placed; break;
      case fusion::placement::PlacementStatus::no_hit: ++no_hit; break;
      case fusion::placement::PlacementStatus::wall_hit: ++wall_hit; break;
      case fusion::placement::PlacementStatus::out_of_range: ++out_of_range; break;
      case fusion::placement::PlacementStatus::invalid_input: ++invalid_input; break;
    }
    p.detection = std::move(d);
    r.items.push_back(std::move(p));
  }
  detections += r.items.size();
  return r;
}

// ---- writer -------------------------------------------------------------------------------

void DetectionStage::Impl::write_loop() {
  for (;;) {
    Result r;
    {
      std::unique_lock lock(mutex);
      result_ready.wait(lock, [&] { return done.contains(next_write) || (workers_alive == 0 && next_write == next_seq); });
      const auto it = done.find(next_write);
      if (it == done.end()) break;  // every worker has gone and everything assigned is written
      r = std::move(it->second);
      done.erase(it);
      ++next_write;
    }
    if (r.skipped || r.error) continue;
    try {
      write_frame(r);
    } catch (const std::exception& ex) {
      // write_frame handles store failures itself; anything else must not end the thread.
      ++write_errors;
      spdlog::error("detection: frame {}: {}", r.event.frame_id, ex.what());
    }
  }
}

std::optional<std::int64_t> DetectionStage::Impl::device_id_of(const ingest::pipeline::PosedFrameEvent& e) {
  if (const auto it = device_ids.find(e.device); it != device_ids.end() && it->second) return it->second;
  std::optional<std::int64_t> id;
  if (const auto f = store.frame(e.frame_id)) id = f->device_id;
  device_ids[e.device] = id;
  return id;
}

void DetectionStage::Impl::prune_sightings(std::int64_t now_ns) {
  // A sighting is needed until its track is confirmed (at most confirm_hits tentative gaps) or a
  // failed write is retried; a minute covers both with room to spare.
  const double horizon_s = std::max(60.0, 4.0 * options.tracker.confirm_hits * options.tracker.max_tentative_gap_s);
  const std::int64_t oldest = now_ns - static_cast<std::int64_t>(horizon_s * 1e9);
  std::erase_if(sightings, [&](const auto& kv) { return kv.second.time_ns < oldest; });
}

void DetectionStage::Impl::write_frame(const Result& r) {
  const auto& e = r.event;
  const std::int64_t time_ns = e.utc_ns != 0 ? e.utc_ns : e.host_ns;
  std::optional<std::int64_t> device_id;
  try {
    device_id = device_id_of(e);
  } catch (const std::exception& ex) {
    spdlog::warn("detection: cannot read frame {} from {}: {}", e.frame_id, store.database_path().string(), ex.what());
  }

  // The tracker runs whatever the store does: its state must follow every frame.
  std::vector<fusion::tracking::Sighting> sightings_in;
  std::vector<std::int64_t> handles(r.items.size(), 0);
  for (std::size_t i = 0; i < r.items.size(); ++i) {
    const PlacedDetection& p = r.items[i];
    handles[i] = next_handle++;
    SightingInfo info;
    info.world_id = e.world_id;
    info.host_ns = e.host_ns;
    if (e.utc_ns != 0) info.utc_ns = e.utc_ns;
    info.device_id = device_id;
    info.surface = surface_name(p.placement);
    info.range_check = std::string(fusion::placement::to_string(p.placement.range_consistent));
    info.time_ns = time_ns;
    sightings[handles[i]] = info;
    if (p.placement.status != fusion::placement::PlacementStatus::placed || !p.placement.p_W_m) continue;
    if (!options.track_range_inconsistent && p.placement.range_consistent == fusion::placement::RangeConsistency::inconsistent) {
      ++untracked_range_inconsistent;
      continue;
    }
    fusion::tracking::Sighting s;
    s.label = p.detection.label;
    s.p_W_m = *p.placement.p_W_m;
    s.cov_W_m2 = p.placement.covariance_m2;
    if (!p.placement.covariance_valid || !s.cov_W_m2.allFinite()) s.cov_W_m2 = Eigen::Matrix3d::Identity();
    s.appearance = p.appearance;
    s.confidence = p.detection.confidence;
    s.source_id = device_id.value_or(0);
    s.handle = handles[i];
    sightings_in.push_back(std::move(s));
  }
  const auto results = tracker.update(time_ns, sightings_in);

  std::set<std::int64_t> touched = retry_tracks;
  for (const auto& res : results)
    if (res.track_id != 0) touched.insert(res.track_id);
  for (const std::int64_t id : tracker.newly_confirmed()) touched.insert(id);

  std::map<std::int64_t, std::int64_t> new_detection_ids;  // handle -> row, this transaction
  std::map<std::int64_t, std::int64_t> new_track_rows;
  std::map<std::int64_t, std::size_t> new_points_written;
  std::uint64_t points_added = 0;
  try {
    ingest::store::Transaction tx(store);
    for (std::size_t i = 0; i < r.items.size(); ++i) {
      const PlacedDetection& p = r.items[i];
      ingest::store::DetectionRecord d;
      d.frame_id = e.frame_id;
      d.detector = description;
      d.label = p.detection.label;
      d.score = std::clamp(p.detection.confidence, 0.0, 1.0);
      d.x_min_px = p.detection.box.x_px;
      d.y_min_px = p.detection.box.y_px;
      d.x_max_px = p.detection.box.right_px();
      d.y_max_px = p.detection.box.bottom_px();
      json meta = {{"placement", std::string(fusion::placement::to_string(p.placement.status))},
                   {"range_check", std::string(fusion::placement::to_string(p.placement.range_consistent))}};
      if (p.placement.hit) meta["surface"] = surface_name(p.placement);
      if (p.placement.p_W_m) {
        meta["p_W_m"] = vector_json(*p.placement.p_W_m);
        if (p.placement.covariance_valid) meta["cov_W_m2"] = matrix_json(p.placement.covariance_m2);
        if (std::isfinite(p.placement.range_m)) meta["range_m"] = p.placement.range_m;
      }
      if (device_id) meta["device_id"] = *device_id;
      d.meta = std::move(meta);
      new_detection_ids[handles[i]] = store.add_detection(d);
    }
    for (const std::int64_t tracker_id : touched) {
      const fusion::tracking::Track* t = tracker.track(tracker_id);
      if (!t || t->id == 0) continue;
      std::int64_t row = 0;
      if (const auto it = track_rows.find(tracker_id); it != track_rows.end()) {
        row = it->second;
      } else {
        ingest::store::TrackRecord tr;
        tr.session_id = e.session_id;
        tr.label = t->label;
        tr.meta = {{"tracker_id", tracker_id}, {"detector", description}};
        row = store.add_track(tr);
        new_track_rows[tracker_id] = row;
      }
      std::size_t from = 0;
      if (const auto it = points_written.find(tracker_id); it != points_written.end()) from = it->second;
      for (std::size_t k = from; k < t->points.size(); ++k) {
        const fusion::tracking::TrackPoint& pt = t->points[k];
        ingest::store::TrackPointRecord rec;
        rec.track_id = row;
        rec.p_W_m = {pt.filtered_W_m.x(), pt.filtered_W_m.y(), pt.filtered_W_m.z()};
        json meta = {{"cov_W_m2", matrix_json(pt.filtered_cov_W_m2)},
                     {"v_W_mps", vector_json(pt.velocity_W_mps)},
                     {"confidence", std::clamp(pt.confidence, 0.0, 1.0)}};
        if (const auto si = sightings.find(pt.handle); si != sightings.end()) {
          const SightingInfo& info = si->second;
          rec.world_id = info.world_id;
          rec.host_ns = info.host_ns;
          rec.utc_ns = info.utc_ns;
          rec.device_id = info.device_id;
          if (const auto nd = new_detection_ids.find(pt.handle); nd != new_detection_ids.end())
            rec.detection_id = nd->second;
          else
            rec.detection_id = info.detection_id;
          if (!info.surface.empty()) meta["placement"] = info.surface;
          meta["range_check"] = info.range_check;
        } else {
          // Pruned (a retry long after the sighting): the tracker's time is UTC for frames that had one.
          rec.world_id = e.world_id;
          rec.utc_ns = pt.time_ns;
          if (pt.source_id != 0) rec.device_id = pt.source_id;
        }
        rec.meta = std::move(meta);
        store.add_track_point(rec);
        ++points_added;
      }
      new_points_written[tracker_id] = t->points.size();
    }
    tx.commit();
  } catch (const std::exception& ex) {
    ++write_errors;
    for (const std::int64_t id : touched) retry_tracks.insert(id);
    spdlog::error("detection: cannot store the detections of frame {} in {}: {} (the frame's detections are lost, its "
                  "track points are retried with the next frame)",
                  e.frame_id, store.database_path().string(), ex.what());
    prune_sightings(time_ns);
    return;
  }
  for (const auto& [h, id] : new_detection_ids)
    if (const auto it = sightings.find(h); it != sightings.end()) it->second.detection_id = id;
  for (const auto& [tid, row] : new_track_rows) track_rows[tid] = row;
  for (const auto& [tid, n] : new_points_written) points_written[tid] = n;
  retry_tracks.clear();
  tracks_confirmed += new_track_rows.size();
  track_points += points_added;
  prune_sightings(time_ns);
}

} // namespace ave::ingest::detection_stage
