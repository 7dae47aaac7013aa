#include "fusion/camera_tracking/camera_tracking.hpp"

#include "ave/base/core/error.hpp"
#include "ave/perception/detect/appearance.hpp"

#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

namespace ave::fusion::camera_tracking {

namespace {

constexpr std::int64_t kHandleStride = 1 << 20;  // detections per frame never come near this

std::optional<int> frame_number(const std::filesystem::path& p) {
  const std::string stem = p.stem().string();
  if (stem.empty() || stem.size() > 9) return std::nullopt;
  if (!std::all_of(stem.begin(), stem.end(), [](unsigned char c) { return std::isdigit(c) != 0; })) return std::nullopt;
  return std::stoi(stem);
}

bool is_image_extension(std::string ext) {
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png";
}

} // namespace

std::vector<NumberedFrame> list_numbered_frames(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::directory_iterator it(dir, ec);
  if (ec) throw base::core::InputError(dir.string(), "cannot read the frames directory: " + ec.message());
  std::vector<NumberedFrame> frames;
  for (const auto& entry : it) {
    if (!entry.is_regular_file() || !is_image_extension(entry.path().extension().string())) continue;
    if (const auto n = frame_number(entry.path())) frames.push_back({*n, entry.path()});
  }
  if (frames.empty()) throw base::core::InputError(dir.string(), "no numbered image files (e.g. 000001.jpg) in the frames directory");
  std::sort(frames.begin(), frames.end(), [](const auto& a, const auto& b) { return a.frame < b.frame; });
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (frames[i].frame == frames[i - 1].frame)
      throw base::core::InputError(dir.string(), "two files have frame number " + std::to_string(frames[i].frame) + ": " +
                                         frames[i - 1].path.filename().string() + ", " + frames[i].path.filename().string());
  return frames;
}

std::vector<FrameDetections> detect_frames(const std::vector<NumberedFrame>& frames,
                                           const perception::detect::DetectorOptions& options, int workers,
                                           const std::function<void(std::size_t, std::size_t)>& progress) {
  std::vector<FrameDetections> out(frames.size());
  workers = std::clamp(workers, 1, 64);
  std::atomic<std::size_t> next{0};
  std::mutex mutex;
  std::condition_variable done_cv;
  std::size_t done = 0;
  std::exception_ptr failure;

  auto work = [&] {
    try {
      perception::detect::Detector detector(options);
      for (std::size_t i = next++; i < frames.size(); i = next++) {
        const cv::Mat image = cv::imread(frames[i].path.string(), cv::IMREAD_COLOR);
        if (image.empty()) throw base::core::InputError(frames[i].path.string(), "cannot read the image");
        const auto t0 = std::chrono::steady_clock::now();
        FrameDetections fd;
        fd.frame = frames[i].frame;
        fd.detections = detector.detect(image);
        fd.detect_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
        for (const auto& d : fd.detections) fd.appearance.push_back(perception::detect::appearance_descriptor(image, d.box));
        std::lock_guard lock(mutex);
        out[i] = std::move(fd);
        ++done;
        done_cv.notify_all();
      }
    } catch (...) {
      std::lock_guard lock(mutex);
      if (!failure) failure = std::current_exception();
      next = frames.size();  // the others stop at their next frame
      done_cv.notify_all();
    }
  };
  std::vector<std::jthread> pool;
  for (int w = 0; w < workers; ++w) pool.emplace_back(work);
  {
    std::unique_lock lock(mutex);
    std::size_t reported = 0;
    while (done < frames.size() && !failure) {
      done_cv.wait(lock, [&] { return done != reported || failure; });
      reported = done;
      if (progress) {
        lock.unlock();
        progress(reported, frames.size());
        lock.lock();
      }
    }
  }
  pool.clear();  // joins
  if (failure) std::rethrow_exception(failure);
  return out;
}

fusion::tracking::TrackerOptions video_tracker_options() {
  fusion::tracking::TrackerOptions o;
  o.confirm_hits = 5;
  return o;
}

nlohmann::json CameraTrackingOptions::to_json() const {
  return {{"fps", fps},
          {"drop_range_inconsistent", drop_range_inconsistent},
          {"max_interpolation_gap_frames", max_interpolation_gap_frames},
          {"report_truncated", report_truncated},
          {"smooth_box_half_window_frames", smooth_box_half_window_frames},
          {"truncation_margin_px", truncation_margin_px},
          {"placement",
           {{"foot_sigma_fraction_of_height", placement.foot_sigma_fraction_of_height},
            {"foot_sigma_floor_px", placement.foot_sigma_floor_px},
            {"max_range_m", placement.max_range_m},
            {"range_tolerance_fraction", placement.range_tolerance_fraction}}},
          {"tracker", tracker.to_json()}};
}

nlohmann::json TrackingStats::to_json() const {
  return {{"frames", frames},       {"detections", detections}, {"placed", placed},
          {"dropped_range", dropped_range}, {"not_placed", not_placed}, {"tracked", tracked},
          {"interpolated", interpolated},   {"truncated", truncated}, {"tracks", tracks}};
}

TrackingOutput track_camera_frames(const fusion::placement::PixelCamera& camera,
                                   const Eigen::Matrix<double, 6, 6>& pose_covariance,
                                   const world::raycast::WorldRaycaster& world, const std::vector<FrameDetections>& frames,
                                   const CameraTrackingOptions& options) {
  TrackingOutput out;
  fusion::tracking::WorldTracker tracker(options.tracker);
  if (!(options.fps > 0)) throw std::invalid_argument("camera tracking: fps must be > 0");

  for (std::size_t fi = 0; fi < frames.size(); ++fi) {
    const FrameDetections& fd = frames[fi];
    ++out.stats.frames;
    std::vector<fusion::tracking::Sighting> sightings;
    for (std::size_t di = 0; di < fd.detections.size(); ++di) {
      const perception::detect::Detection& d = fd.detections[di];
      ++out.stats.detections;
      const fusion::placement::Placement p = fusion::placement::place(camera, pose_covariance, d, world, options.placement);
      if (p.status != fusion::placement::PlacementStatus::placed) {
        ++out.stats.not_placed[std::string(fusion::placement::to_string(p.status))];
        continue;
      }
      ++out.stats.placed;
      spdlog::debug("frame {} {} box {:.0f},{:.0f},{:.0f},{:.0f} conf {:.2f}: at ({:.2f}, {:.2f}) m, range {:.1f} m, implied height {:.2f} m, {}",
                    fd.frame, d.label, d.box.x_px, d.box.y_px, d.box.w_px, d.box.h_px, d.confidence, p.p_W_m->x(),
                    p.p_W_m->y(), p.range_m, p.implied_height_m, fusion::placement::to_string(p.range_consistent));
      if (options.drop_range_inconsistent && p.range_consistent == fusion::placement::RangeConsistency::inconsistent) {
        ++out.stats.dropped_range;
        continue;
      }
      fusion::tracking::Sighting s;
      s.label = d.label;
      s.p_W_m = *p.p_W_m;
      s.cov_W_m2 = p.covariance_valid ? p.covariance_m2 : Eigen::Matrix3d::Identity();
      if (di < fd.appearance.size()) s.appearance = fd.appearance[di];
      s.confidence = d.confidence;
      s.handle = static_cast<std::int64_t>(fi) * kHandleStride + static_cast<std::int64_t>(di);
      sightings.push_back(std::move(s));
    }
    const auto time_ns = static_cast<std::int64_t>(std::llround((fd.frame - 1) / options.fps * 1e9));
    tracker.update(time_ns, sightings);
  }

  for (const fusion::tracking::Track* track : tracker.confirmed_tracks()) {
    ++out.stats.tracks;
    std::vector<TrackedBox> boxes;
    for (const fusion::tracking::TrackPoint& point : track->points) {
      const auto fi = static_cast<std::size_t>(point.handle / kHandleStride);
      const auto di = static_cast<std::size_t>(point.handle % kHandleStride);
      const perception::detect::Detection& d = frames[fi].detections[di];
      const double m = options.truncation_margin_px;
      const bool truncated = d.box.x_px <= m || d.box.y_px <= m || d.box.right_px() >= camera.width_px() - m ||
                             d.box.bottom_px() >= camera.height_px() - m;
      boxes.push_back({frames[fi].frame, track->id, track->label, d.box, d.confidence, point.filtered_W_m, false, truncated});
    }
    out.stats.tracked += boxes.size();
    if (options.smooth_box_half_window_frames > 0) {
      const std::vector<TrackedBox> raw = boxes;
      const int half = options.smooth_box_half_window_frames;
      for (std::size_t i = 0; i < raw.size(); ++i) {
        double x = 0, y = 0, w = 0, h = 0;
        int n = 0;
        for (std::size_t j = (i >= std::size_t(half) ? i - half : 0); j < raw.size() && j <= i + half; ++j) {
          if (std::abs(raw[j].frame - raw[i].frame) > half) continue;
          x += raw[j].box.x_px + 0.5 * raw[j].box.w_px;  // centres and sizes, so the mean box stays centred
          y += raw[j].box.bottom_px();
          w += raw[j].box.w_px;
          h += raw[j].box.h_px;
          ++n;
        }
        const double cx = x / n, foot = y / n, mw = w / n, mh = h / n;
        boxes[i].box = {cx - 0.5 * mw, foot - mh, mw, mh};
      }
    }
    // Fill short gaps: a person hidden for a few frames behind another did not vanish.
    std::vector<TrackedBox> filled;
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      if (i > 0) {
        const TrackedBox& a = boxes[i - 1];
        const TrackedBox& b = boxes[i];
        const int gap = b.frame - a.frame - 1;
        if (gap > 0 && gap <= options.max_interpolation_gap_frames) {
          for (int k = 1; k <= gap; ++k) {
            const double u = double(k) / double(gap + 1);
            TrackedBox m = a;
            m.frame = a.frame + k;
            m.box = {a.box.x_px + u * (b.box.x_px - a.box.x_px), a.box.y_px + u * (b.box.y_px - a.box.y_px),
                     a.box.w_px + u * (b.box.w_px - a.box.w_px), a.box.h_px + u * (b.box.h_px - a.box.h_px)};
            m.confidence = std::min(a.confidence, b.confidence);
            m.p_W_m = a.p_W_m + u * (b.p_W_m - a.p_W_m);
            m.interpolated = true;
            m.truncated = a.truncated || b.truncated;
            filled.push_back(m);
            ++out.stats.interpolated;
          }
        }
      }
      filled.push_back(boxes[i]);
    }
    for (const TrackedBox& b : filled) {
      if (b.truncated && !options.report_truncated) {
        ++out.stats.truncated;
        continue;
      }
      out.boxes.push_back(b);
    }
  }
  std::sort(out.boxes.begin(), out.boxes.end(), [](const TrackedBox& a, const TrackedBox& b) {
    return a.frame != b.frame ? a.frame < b.frame : a.track_id < b.track_id;
  });
  return out;
}

} // namespace ave::fusion::camera_tracking
