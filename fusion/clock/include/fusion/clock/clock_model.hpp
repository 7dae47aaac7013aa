#pragma once
// Device clock -> host clock mapping, estimated online from the (device_ns, host_ns) pairs that
// every sample carries (CONVENTIONS.md: device time, host CLOCK_MONOTONIC at arrival).
//
// Model: host_ns = device_ns + offset + drift * (device_ns - device_ref), i.e. host ≈ device·(1+drift)
// + const. A sample's arrival time is its true host time plus a delivery delay that is never
// negative (USB/Bluetooth/IPC queues, scheduler jitter, bursts). So the true mapping is the LOWER
// envelope of the points, not their mean: the model fits the lower convex hull of the points in a
// sliding window (the linear-programming clock estimator of Moon, Skelly and Towsley, "Estimation
// and removal of clock skew from network delay measurements", 1999): the line below every point
// that is highest at the window's centre, i.e. the hull edge over the mean device time.
//
// To bound the work, points are binned by device time (`bucket_ns`) and each bin keeps its
// lowest point (host - device); within a 100 ms bin drift moves the line by nanoseconds.
//
// Discontinuities: a device reboot (device time goes back), a host suspend (host monotonic time
// stops while the device clock runs: host - device drops), a device clock step. Points that lie
// more than `jump_threshold_ns` BELOW the fitted line (negative delay: impossible unless the
// mapping changed), points whose device time goes back by more than `reorder_tolerance_ns`, and
// points that stay more than `max_delay_ns` above the line for `persistent_delay_ns` of host time
// are held as candidates; `jump_confirm_points` consecutive candidates reset the model (a counted
// jump), a single one is rejected and counted, so one corrupt stamp cannot move the envelope.
// A persistent delivery lag longer than `max_delay_ns` is indistinguishable from a clock step and
// is treated as one.
//
// Thread safety: none inside. No global state; the same observations give bit-identical output.
#include "ave/base/core/sensor_samples.hpp"

#include <cstddef>
#include "ave/base/options/options.hpp"

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

namespace ave::fusion::clock {

struct ClockModelOptions {
  std::int64_t window_ns = 60'000'000'000;            // sliding window of device time (> 0)
  std::int64_t bucket_ns = 100'000'000;               // bin width (> 0, < window_ns)
  std::int64_t reorder_tolerance_ns = 1'000'000'000;  // interleaved streams may step back this much
  std::int64_t jump_threshold_ns = 100'000'000;       // undercut of the line that means a jump (> 0)
  std::int64_t max_delay_ns = 2'000'000'000;          // delay above which a point is suspicious (> 0)
  std::int64_t persistent_delay_ns = 5'000'000'000;   // host time a high-delay streak must last
  int jump_confirm_points = 3;                        // consecutive candidates that confirm a jump
  double max_drift_ppm = 1000.0;                      // |drift| bound; steeper hull edges are clamped
  // Below this span of device time in the window, the drift is not estimated from the window (it
  // would be noise over a short baseline); the previous estimate (0 at start) is kept.
  std::int64_t min_drift_span_ns = 2'000'000'000;

  // The one list of the members (ave/base/options): keys, units, ranges. It drives to_string
  // ("key=value" lines), parse (what to_string writes; '#' starts a comment; unknown keys, bad
  // values and values out of range throw ave::base::core::InputError naming `source`), the JSON of
  // the daemon's configuration and the table in docs/CONFIG.md.
  void visit(base::options::Fields& f);
  std::string to_string() const;
  static ClockModelOptions parse(const std::string& text, const std::string& source = "clock options");
  // Throws std::invalid_argument when a value is out of range.
  void validate() const;
};

struct ClockModelCounters {
  std::uint64_t observed = 0;
  std::uint64_t accepted = 0;
  std::uint64_t rejected_no_host_time = 0;  // host_ns <= 0 (unknown)
  std::uint64_t rejected_out_of_range = 0;  // |device_ns| or host_ns beyond 2^62 (corrupt stamps)
  std::uint64_t rejected_out_of_order = 0;  // device time behind the newest by > reorder tolerance
  std::uint64_t rejected_undercut = 0;      // below the line by > jump threshold, not confirmed
  std::uint64_t jumps_detected = 0;         // confirmed discontinuities: the model was reset
  std::uint64_t rejected() const { return rejected_no_host_time + rejected_out_of_range + rejected_out_of_order + rejected_undercut; }
};

class ClockModel {
public:
  enum class Observation { accepted, rejected_no_host_time, rejected_out_of_range, rejected_out_of_order, rejected_undercut, jump_reset };

  // Throws std::invalid_argument when `options` are out of range (ClockModelOptions::validate).
  explicit ClockModel(ClockModelOptions options = {});

  // One (device, host) pair. Returns what became of it; every rejection is counted.
  Observation observe(const base::core::SampleTime& t);

  // True once at least one point was accepted since the last reset.
  bool valid() const { return have_fit_; }
  // The host time of a device time; nullopt before the first point or for |device_ns| > 2^62.
  // Extrapolates linearly outside
  // the window (the caller decides how far it trusts that).
  std::optional<std::int64_t> to_host_ns(std::int64_t device_ns) const;
  // The inverse mapping; nullopt before the first point or for |host_ns| > 2^62.
  std::optional<std::int64_t> to_device_ns(std::int64_t host_ns) const;
  // Estimated drift (host rate relative to device rate, minus 1), parts per million.
  double drift_ppm() const { return drift_ * 1e6; }

  const ClockModelCounters& counters() const { return counters_; }
  const ClockModelOptions& options() const { return options_; }
  std::size_t buckets_in_window() const { return buckets_.size(); }

private:
  struct Bucket {
    std::int64_t index;  // floor((device - device_ref) / bucket_ns)
    double x;            // device - device_ref, ns
    double y;            // (host - device) - base_, ns: the lowest in the bin
  };

  void reset_to(const std::vector<base::core::SampleTime>& seed);
  void add_point(const base::core::SampleTime& t);
  void refit();
  double line_y(double x) const { return offset_ + drift_ * x; }
  Observation candidate(const base::core::SampleTime& t, int& streak, Observation rejection);

  ClockModelOptions options_;
  ClockModelCounters counters_;

  bool have_fit_ = false;
  std::int64_t device_ref_ = 0;
  std::int64_t host_ref_ = 0;
  std::int64_t base_ = 0;  // host_ref_ - device_ref_
  std::int64_t newest_device_ns_ = 0;
  std::deque<Bucket> buckets_;
  double offset_ = 0.0;  // fitted line y = offset_ + drift_ * x
  double drift_ = 0.0;

  // Jump detection: consecutive suspicious points and the points themselves (the seed of a reset).
  int backward_streak_ = 0;
  int undercut_streak_ = 0;
  int delay_streak_ = 0;
  std::int64_t delay_streak_start_host_ns_ = 0;
  std::vector<base::core::SampleTime> candidates_;
};

} // namespace ave::fusion::clock
