#pragma once
// Private to ave_fusion_orientation: what the offline Rauch-Tung-Striebel smoother needs
// (keep_smoother_history) and the smoother itself. It owns one event per propagation or
// covariance change: the error-state transition into it, the nominal state and error covariance
// just after it (the prior) and after the updates that followed it (the posterior), and the gyro
// sample held then. Around each event the filter calls close() with its state before it and
// open() with its state after it.
//
// Units: as OrientationEstimate (rad, rad/s, rad², device nanoseconds). Thread safety: none; a
// value member of one filter.
#include "orientation_math.hpp"

#include "fusion/orientation/orientation_filter.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace ave::fusion::orientation::orientation_detail {

class OrientationSmoother {
public:
  // Stores the state after the last event's updates (nothing before the first event).
  void close(const Eigen::Quaterniond& q, const Eigen::Vector3d& b, const Mat6& P);
  // A new event at device_ns: transition F = [[I, G], [0, I]] into it, nothing flowing back
  // across it when chain_break, the state (q, b, P) after it and the gyro sample held.
  void open(const Eigen::Matrix3d& G, bool chain_break, std::int64_t device_ns, const Eigen::Quaterniond& q,
            const Eigen::Vector3d& b, const Mat6& P, const Eigen::Vector3d& omega_raw);
  std::size_t size() const { return events_.size(); }
  // The smoothed states (see OrientationFilter::smooth), the filter's current state (q, b, P)
  // being the posterior of the last event.
  std::vector<OrientationEstimate> smooth(const Eigen::Quaterniond& q, const Eigen::Vector3d& b, const Mat6& P) const;

private:
  struct Nominal {
    Eigen::Quaterniond q;
    Eigen::Vector3d b;
    Mat6 P;
  };
  struct Event {
    std::int64_t device_ns;
    bool chain_break;           // nothing flows back across this event
    Eigen::Matrix3d G;          // F = [[I, G], [0, I]] for the step into this event (-R dt)
    Nominal prior;              // just after the event (propagation / inflation)
    Nominal post;               // after the updates that followed (until the next event)
    Eigen::Vector3d omega_raw;  // the gyro sample held at the event
  };
  std::vector<Event> events_;
};

} // namespace ave::fusion::orientation::orientation_detail
