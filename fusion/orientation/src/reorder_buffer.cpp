// Reorder buffer of OrientationFilter's asynchronous path; see reorder_buffer.hpp.
#include "reorder_buffer.hpp"

#include <algorithm>

namespace ave::fusion::orientation::orientation_detail {

bool ReorderBuffer::push(SensorKind kind, std::int64_t device_ns, const Eigen::Vector3d& v,
                         OrientationWarnings& warnings) {
  if (device_ns < drained_ns_ || (device_ns == drained_ns_ && kind <= SensorKind::gyro)) {
    ++warnings.late_samples;
    return false;
  }
  if (device_ns == last_ns_[static_cast<std::size_t>(kind)]) {
    ++warnings.duplicate_samples;
    return false;
  }
  for (const Pending& p : pending_) {
    if (p.kind == kind && p.device_ns == device_ns) {
      ++warnings.duplicate_samples;
      return false;
    }
  }
  Pending item{device_ns, kind, seq_++, v};
  auto less = [](const Pending& a, const Pending& b) {
    if (a.device_ns != b.device_ns) return a.device_ns < b.device_ns;
    if (a.kind != b.kind) return a.kind < b.kind;
    return a.seq < b.seq;
  };
  pending_.insert(std::upper_bound(pending_.begin(), pending_.end(), item, less), item);
  newest_ns_ = std::max(newest_ns_, device_ns);
  return true;
}

std::int64_t ReorderBuffer::horizon(std::int64_t window_ns) const {
  // Saturating: a device time near the int64 minimum must not overflow the subtraction.
  return newest_ns_ < kNever + window_ns ? kNever : newest_ns_ - window_ns;
}

bool ReorderBuffer::advance_to(std::int64_t device_ns) {
  if (device_ns <= drained_ns_) return false;
  drained_ns_ = device_ns;
  return true;
}

} // namespace ave::fusion::orientation::orientation_detail
