#pragma once
// Private to ave_fusion_orientation: the reorder buffer of OrientationFilter's asynchronous path
// (add_gyro/add_accel/add_mag). It owns the samples not yet processed, kept sorted by (device
// time, sensor kind, arrival order), and the device times already processed, against which late
// and duplicate samples are refused. Samples are released in that order once they are older than
// the newest by more than the window; nothing is reordered beyond it.
//
// Units: device nanoseconds; the sample vector is the sensor's own (rad/s, m/s², µT, body).
// Thread safety: none; a value member of one filter.
#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace ave::fusion::orientation::orientation_detail {

// The order of the kinds is the processing order of samples with equal device time.
enum class SensorKind : std::uint8_t { gyro = 0, accel = 1, mag = 2 };

class ReorderBuffer {
public:
  ReorderBuffer() { pending_.reserve(64); }

  // Queues a sample. Returns false, counting it in `warnings`, when it is late (at or before
  // what was already processed) or a duplicate (same kind, same device time).
  bool push(SensorKind kind, std::int64_t device_ns, const Eigen::Vector3d& v, OrientationWarnings& warnings);
  // The newest queued device time minus `window_ns`, saturating at the int64 minimum.
  std::int64_t horizon(std::int64_t window_ns) const;
  // Hands every queued sample at or before `up_to_ns` to process(kind, device_ns, v), in order,
  // and removes them. `process` must not call back into this buffer.
  template <class Process>
  void drain(std::int64_t up_to_ns, Process&& process);
  // Synchronous path (no queueing): false when `device_ns` is not after everything processed;
  // otherwise it becomes the processed time.
  bool advance_to(std::int64_t device_ns);

private:
  struct Pending {
    std::int64_t device_ns;
    SensorKind kind;
    std::uint64_t seq;  // arrival order: ties between equal times broken deterministically
    Eigen::Vector3d v;
  };
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min();

  std::vector<Pending> pending_;  // sorted by (time, kind, seq)
  std::uint64_t seq_ = 0;
  std::int64_t newest_ns_ = kNever;
  std::int64_t drained_ns_ = kNever;                  // device time of the last processed sample
  std::array<std::int64_t, 3> last_ns_ = {kNever, kNever, kNever};  // per kind
};

template <class Process>
void ReorderBuffer::drain(std::int64_t up_to_ns, Process&& process) {
  std::size_t n = 0;
  while (n < pending_.size() && pending_[n].device_ns <= up_to_ns) {
    const Pending& p = pending_[n];
    drained_ns_ = p.device_ns;
    last_ns_[static_cast<std::size_t>(p.kind)] = p.device_ns;
    process(p.kind, p.device_ns, p.v);
    ++n;
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
}

} // namespace ave::fusion::orientation::orientation_detail
