#include "fusion/clock/clock_model.hpp"

#include "ave/base/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ave::fusion::clock {
namespace {

// Candidates kept for re-seeding after a jump: enough for a delay streak of several seconds at
// IMU rates to define the new envelope, bounded so a long streak costs no memory.
constexpr std::size_t kMaxCandidates = 512;
// Stamps beyond 2^62 ns (146 years) are corrupt; inside it every difference fits in int64.
constexpr std::int64_t kTimeLimit = std::int64_t{1} << 62;

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

// Cross product of (a - o) x (b - o): > 0 when o -> a -> b turns counter-clockwise.
double cross(const double ox, const double oy, const double ax, const double ay, const double bx,
             const double by) {
  return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox);
}

} // namespace

// ---------------------------------------------------------------------------------------------
// Options

void ClockModelOptions::visit(base::options::Fields& f) {
  f.add("window_ns", window_ns, {.unit = "ns", .min = 1, .doc = "sliding window of device time"})
      .add("bucket_ns", bucket_ns, {.unit = "ns", .min = 1, .doc = "bin width of the lower envelope (< window_ns)"})
      .add("reorder_tolerance_ns", reorder_tolerance_ns,
           {.unit = "ns", .min = 0, .doc = "how far interleaved streams may step back in device time"})
      .add("jump_threshold_ns", jump_threshold_ns, {.unit = "ns", .min = 1, .doc = "undercut of the line that means a jump"})
      .add("max_delay_ns", max_delay_ns, {.unit = "ns", .min = 1, .doc = "delay above which a point is suspicious"})
      .add("persistent_delay_ns", persistent_delay_ns,
           {.unit = "ns", .min = 1, .doc = "host time a high-delay streak must last to be a jump"})
      .add("jump_confirm_points", jump_confirm_points,
           {.min = 1, .max = 1'000'000, .doc = "consecutive candidates that confirm a jump"})
      .add("max_drift_ppm", max_drift_ppm, {.unit = "ppm", .min = 0, .max = 1e5, .doc = "|drift| bound; steeper hull edges are clamped"})
      .add("min_drift_span_ns", min_drift_span_ns,
           {.unit = "ns", .min = 0, .doc = "device-time span below which the drift is not re-estimated"});
}

void ClockModelOptions::validate() const {
  if (const std::string problem = base::options::range_problem(*this); !problem.empty())
    throw std::invalid_argument("clock model options: " + problem);
  if (bucket_ns >= window_ns) throw std::invalid_argument("clock model options: bucket_ns must be in (0, window_ns)");
}

std::string ClockModelOptions::to_string() const { return base::options::to_text(*this); }

ClockModelOptions ClockModelOptions::parse(const std::string& text, const std::string& source) {
  auto o = base::options::from_text<ClockModelOptions>(text, source);
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw base::core::InputError(source, e.what());
  }
  return o;
}

// ---------------------------------------------------------------------------------------------
// Model

ClockModel::ClockModel(ClockModelOptions options) : options_(options) { options_.validate(); }

ClockModel::Observation ClockModel::observe(const base::core::SampleTime& t) {
  ++counters_.observed;
  if (t.host_ns <= 0) {
    ++counters_.rejected_no_host_time;
    return Observation::rejected_no_host_time;
  }
  if (t.device_ns > kTimeLimit || t.device_ns < -kTimeLimit || t.host_ns > kTimeLimit) {
    ++counters_.rejected_out_of_range;
    return Observation::rejected_out_of_range;
  }
  if (!have_fit_) {
    reset_to({t});
    ++counters_.accepted;
    return Observation::accepted;
  }

  // Device time going back by more than interleaved streams explain: a reboot, or a stray stamp.
  const bool back = t.device_ns < newest_device_ns_ &&
                    (newest_device_ns_ - t.device_ns) > options_.reorder_tolerance_ns;
  if (back) return candidate(t, backward_streak_, Observation::rejected_out_of_order);
  backward_streak_ = 0;

  const double x = static_cast<double>(t.device_ns - device_ref_);
  const double y = static_cast<double>((t.host_ns - t.device_ns) - base_);
  const double residual = y - line_y(x);
  if (residual < -static_cast<double>(options_.jump_threshold_ns)) {
    return candidate(t, undercut_streak_, Observation::rejected_undercut);
  }
  undercut_streak_ = 0;

  if (residual > static_cast<double>(options_.max_delay_ns)) {
    // Harmless for a lower envelope, but if it persists over host time the mapping moved up
    // (the device clock paused while the host ran). A burst after a gap spans little host time.
    if (delay_streak_ == 0) {
      candidates_.clear();
      delay_streak_start_host_ns_ = t.host_ns;
    }
    ++delay_streak_;
    if (candidates_.size() < kMaxCandidates) candidates_.push_back(t);
    if (delay_streak_ >= options_.jump_confirm_points &&
        t.host_ns - delay_streak_start_host_ns_ >= options_.persistent_delay_ns) {
      const std::vector<base::core::SampleTime> seed = candidates_;
      reset_to(seed);
      ++counters_.jumps_detected;
      ++counters_.accepted;
      return Observation::jump_reset;
    }
  } else {
    delay_streak_ = 0;
    candidates_.clear();
  }

  add_point(t);
  ++counters_.accepted;
  return Observation::accepted;
}

ClockModel::Observation ClockModel::candidate(const base::core::SampleTime& t, int& streak, Observation rejection) {
  if (streak == 0) candidates_.clear();
  ++streak;
  if (candidates_.size() < kMaxCandidates) candidates_.push_back(t);
  if (streak < options_.jump_confirm_points) {
    if (rejection == Observation::rejected_out_of_order) ++counters_.rejected_out_of_order;
    else ++counters_.rejected_undercut;
    return rejection;
  }
  const std::vector<base::core::SampleTime> seed = candidates_;
  reset_to(seed);
  ++counters_.jumps_detected;
  ++counters_.accepted;
  return Observation::jump_reset;
}

void ClockModel::reset_to(const std::vector<base::core::SampleTime>& seed) {
  // The drift is a property of the oscillators and survives a reboot or a suspend, so it stays as
  // the prior until the new window is long enough to estimate it again.
  buckets_.clear();
  backward_streak_ = undercut_streak_ = delay_streak_ = 0;
  candidates_.clear();
  const base::core::SampleTime& first = seed.front();
  device_ref_ = first.device_ns;
  host_ref_ = first.host_ns;
  base_ = host_ref_ - device_ref_;
  newest_device_ns_ = first.device_ns;
  have_fit_ = true;
  offset_ = 0.0;
  for (const base::core::SampleTime& s : seed) {
    // Seed points are mutually consistent by construction only roughly; keep those that
    // continue forward in device time.
    if (s.device_ns < newest_device_ns_ && newest_device_ns_ - s.device_ns > options_.reorder_tolerance_ns) continue;
    add_point(s);
  }
}

void ClockModel::add_point(const base::core::SampleTime& t) {
  const std::int64_t rel = t.device_ns - device_ref_;
  const std::int64_t index = floor_div(rel, options_.bucket_ns);
  const double x = static_cast<double>(rel);
  const double y = static_cast<double>((t.host_ns - t.device_ns) - base_);
  bool changed = false;
  auto it = std::lower_bound(buckets_.begin(), buckets_.end(), index,
                             [](const Bucket& b, std::int64_t i) { return b.index < i; });
  if (it != buckets_.end() && it->index == index) {
    if (y < it->y) {
      it->x = x;
      it->y = y;
      changed = true;
    }
  } else {
    buckets_.insert(it, Bucket{index, x, y});
    changed = true;
  }
  newest_device_ns_ = std::max(newest_device_ns_, t.device_ns);
  const double oldest_x = static_cast<double>(newest_device_ns_ - device_ref_ - options_.window_ns);
  while (buckets_.size() > 1 && buckets_.front().x < oldest_x) {
    buckets_.pop_front();
    changed = true;
  }
  if (changed) refit();
}

void ClockModel::refit() {
  const double max_slope = options_.max_drift_ppm * 1e-6;
  const double span = buckets_.back().x - buckets_.front().x;
  double slope = drift_;
  bool from_hull = false;
  if (buckets_.size() >= 2 && span >= static_cast<double>(options_.min_drift_span_ns)) {
    // Lower hull by Andrew's monotone chain; the bins are sorted by x.
    std::vector<std::size_t> hull;
    hull.reserve(buckets_.size());
    for (std::size_t i = 0; i < buckets_.size(); ++i) {
      const Bucket& p = buckets_[i];
      while (hull.size() >= 2) {
        const Bucket& o = buckets_[hull[hull.size() - 2]];
        const Bucket& a = buckets_[hull.back()];
        if (cross(o.x, o.y, a.x, a.y, p.x, p.y) > 0.0) break;
        hull.pop_back();
      }
      hull.push_back(i);
    }
    // The LP optimum (maximise the line's sum over the points subject to lying below all of them)
    // is the hull edge spanning the mean x.
    double mean_x = 0.0;
    for (const Bucket& b : buckets_) mean_x += b.x;
    mean_x /= static_cast<double>(buckets_.size());
    std::size_t k = 0;
    while (k + 2 < hull.size() && buckets_[hull[k + 1]].x < mean_x) ++k;
    const Bucket& a = buckets_[hull[k]];
    const Bucket& b = buckets_[hull[k + 1]];
    slope = (b.y - a.y) / (b.x - a.x);
    from_hull = std::abs(slope) <= max_slope;
    if (from_hull) {
      drift_ = slope;
      offset_ = a.y - slope * a.x;
      return;
    }
  }
  // Fixed slope (prior, or a clamped hull edge): the highest line of that slope under all points.
  slope = std::clamp(slope, -max_slope, max_slope);
  double offset = std::numeric_limits<double>::infinity();
  for (const Bucket& b : buckets_) offset = std::min(offset, b.y - slope * b.x);
  drift_ = slope;
  offset_ = offset;
}

std::optional<std::int64_t> ClockModel::to_host_ns(std::int64_t device_ns) const {
  if (!have_fit_ || device_ns > kTimeLimit || device_ns < -kTimeLimit) return std::nullopt;
  const double x = static_cast<double>(device_ns - device_ref_);
  return device_ns + base_ + static_cast<std::int64_t>(std::llround(line_y(x)));
}

std::optional<std::int64_t> ClockModel::to_device_ns(std::int64_t host_ns) const {
  if (!have_fit_ || host_ns > kTimeLimit || host_ns < -kTimeLimit) return std::nullopt;
  // host = host_ref + offset + (1 + drift) * x with x = device - device_ref (see the header).
  const double u = static_cast<double>(host_ns - host_ref_) - offset_;
  const double x = u / (1.0 + drift_);
  return device_ref_ + static_cast<std::int64_t>(std::llround(x));
}

} // namespace ave::fusion::clock
