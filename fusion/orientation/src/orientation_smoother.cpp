// Offline Rauch-Tung-Striebel smoother of OrientationFilter; see orientation_smoother.hpp.
#include "orientation_smoother.hpp"

#include <Eigen/Cholesky>

namespace ave::fusion::orientation::orientation_detail {

void OrientationSmoother::close(const Eigen::Quaterniond& q, const Eigen::Vector3d& b, const Mat6& P) {
  if (events_.empty()) return;
  Event& e = events_.back();
  e.post.q = q;
  e.post.b = b;
  e.post.P = P;
}

void OrientationSmoother::open(const Eigen::Matrix3d& G, bool chain_break, std::int64_t device_ns,
                               const Eigen::Quaterniond& q, const Eigen::Vector3d& b, const Mat6& P,
                               const Eigen::Vector3d& omega_raw) {
  Event e;
  e.device_ns = device_ns;
  e.chain_break = chain_break;
  e.G = G;
  e.prior = Nominal{q, b, P};
  e.post = e.prior;
  e.omega_raw = omega_raw;
  events_.push_back(e);
}

std::vector<OrientationEstimate> OrientationSmoother::smooth(const Eigen::Quaterniond& q, const Eigen::Vector3d& b,
                                                            const Mat6& P) const {
  std::vector<OrientationEstimate> out;
  const std::size_t n = events_.size();
  if (n == 0) return out;
  // The filtered state after event k's updates: stored at the next event, the current state
  // for the last one.
  auto filtered = [&](std::size_t k) {
    return k + 1 < n ? events_[k].post : Nominal{q, b, P};
  };
  std::vector<Nominal> s(n);
  s[n - 1] = filtered(n - 1);
  for (std::size_t k = n - 1; k-- > 0;) {
    const Event& next = events_[k + 1];
    const Nominal f = filtered(k);
    if (next.chain_break) {
      s[k] = f;
      continue;
    }
    Mat6 F = Mat6::Identity();
    F.topRightCorner<3, 3>() = next.G;
    // C = P_k Fᵀ P_prior⁻¹, computed as (P_prior⁻¹ F P_k)ᵀ with both P symmetric.
    const Eigen::LDLT<Mat6> ldlt(next.prior.P);
    const Mat6 C = ldlt.solve(F * f.P).transpose();
    // Smoothed error of the next event's prior nominal state, mapped back through the gain.
    Vec6 d;
    d.head<3>() = quat_log(s[k + 1].q * next.prior.q.conjugate());
    d.tail<3>() = s[k + 1].b - next.prior.b;
    const Vec6 dk = C * d;
    if (!dk.allFinite()) {
      s[k] = f;
      continue;
    }
    s[k].q = (quat_exp(dk.head<3>()) * f.q).normalized();
    s[k].b = f.b + dk.tail<3>();
    const Mat6 Ps = f.P + C * (s[k + 1].P - next.prior.P) * C.transpose();
    s[k].P = 0.5 * (Ps + Ps.transpose());
  }
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    // Several events at one time (a propagation and an inflation): the last one holds the state.
    if (k + 1 < n && events_[k + 1].device_ns == events_[k].device_ns) continue;
    OrientationEstimate e;
    e.device_ns = events_[k].device_ns;
    e.q_W_B = s[k].q;
    e.gyro_bias_rad_s = s[k].b;
    e.rotation_cov_rad2 = s[k].P.topLeftCorner<3, 3>();
    e.omega_B_rad_s = events_[k].omega_raw - s[k].b;
    out.push_back(e);
  }
  return out;
}

} // namespace ave::fusion::orientation::orientation_detail
