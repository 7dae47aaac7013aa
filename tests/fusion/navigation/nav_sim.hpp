#pragma once
// Synthetic GNSS/INS data with ground truth for the navigation tests: a trajectory given as
// position/velocity/acceleration/attitude functions of time, an accelerometer with white noise
// and a constant bias, and GNSS fixes with white noise.
#include "fusion/navigation/navigation_filter.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <random>
#include <vector>

namespace ave::fusion::test {

constexpr std::int64_t kS = 1'000'000'000;

inline double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
// Box-Muller on the raw generator output: identical on every standard library.
inline double gauss(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform01(rng), u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}
inline Eigen::Vector3d gauss3(std::mt19937_64& rng) { return {gauss(rng), gauss(rng), gauss(rng)}; }

struct Trajectory {
  std::function<Eigen::Vector3d(double)> p, v, a;
  std::function<Eigen::Quaterniond(double)> q;
};

inline Trajectory constant_velocity(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0) {
  Trajectory t;
  t.p = [=](double s) { return Eigen::Vector3d(p0 + v0 * s); };
  t.v = [=](double) { return v0; };
  t.a = [](double) { return Eigen::Vector3d::Zero().eval(); };
  t.q = [](double) { return Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())); };
  return t;
}

// A horizontal circle of radius r (m) at speed (m/s); the body turns with the heading.
inline Trajectory circle(double r, double speed) {
  const double w = speed / r;
  Trajectory t;
  t.p = [=](double s) { return Eigen::Vector3d(r * std::cos(w * s), r * std::sin(w * s), 10.0); };
  t.v = [=](double s) { return Eigen::Vector3d(-r * w * std::sin(w * s), r * w * std::cos(w * s), 0.0); };
  t.a = [=](double s) { return Eigen::Vector3d(-r * w * w * std::cos(w * s), -r * w * w * std::sin(w * s), 0.0); };
  t.q = [=](double s) { return Eigen::Quaterniond(Eigen::AngleAxisd(w * s + 0.5, Eigen::Vector3d::UnitZ())); };
  return t;
}

struct SimOptions {
  double duration_s = 60.0;
  double imu_rate_hz = 100.0;
  double accel_noise_density = 0.02;            // m/s²/√Hz
  Eigen::Vector3d accel_bias_B{0.04, -0.03, 0.02};
  double gnss_rate_hz = 1.0;
  double gnss_sigma_h_m = 2.0, gnss_sigma_v_m = 3.0;
  double outage_from_s = -1.0, outage_to_s = -1.0;  // no fixes in [from, to)
  double gravity = 9.80665;
  std::uint64_t seed = 1;
};

struct SimEvent {
  bool is_fix = false;
  std::int64_t t_ns = 0;
  Eigen::Vector3d f_B = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  navigation::PositionFix fix;
};

inline std::int64_t to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

// Events in time order: accelerometer samples, and fixes (a fix at the same time as a sample
// follows it).
inline std::vector<SimEvent> simulate(const Trajectory& tr, const SimOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::vector<SimEvent> ev;
  const double sigma = o.accel_noise_density * std::sqrt(o.imu_rate_hz);
  const auto n_imu = static_cast<std::int64_t>(o.duration_s * o.imu_rate_hz);
  const auto imu_per_fix = static_cast<std::int64_t>(std::llround(o.imu_rate_hz / o.gnss_rate_hz));
  for (std::int64_t k = 0; k <= n_imu; ++k) {
    const double t = static_cast<double>(k) / o.imu_rate_hz;
    SimEvent e;
    e.t_ns = to_ns(t);
    e.q = tr.q(t);
    e.f_B = e.q.conjugate() * (tr.a(t) + Eigen::Vector3d(0, 0, o.gravity)) + o.accel_bias_B + sigma * gauss3(rng);
    ev.push_back(e);
    if (k % imu_per_fix == 0 && !(t >= o.outage_from_s && t < o.outage_to_s)) {
      SimEvent f;
      f.is_fix = true;
      f.t_ns = e.t_ns;
      f.fix.t_ns = e.t_ns;
      const Eigen::Vector3d sig(o.gnss_sigma_h_m, o.gnss_sigma_h_m, o.gnss_sigma_v_m);
      f.fix.p_W_m = tr.p(t) + sig.cwiseProduct(gauss3(rng));
      f.fix.cov_p_m2 = sig.cwiseProduct(sig).asDiagonal();
      ev.push_back(f);
    }
  }
  return ev;
}

inline const Eigen::Matrix3d kAttitudeCov = Eigen::Matrix3d::Identity() * 1e-6;

inline void feed(navigation::NavigationFilter& nav, const SimEvent& e) {
  if (e.is_fix) nav.add_fix(e.fix);
  else nav.add_accel(e.t_ns, e.f_B, e.q, kAttitudeCov);
}

} // namespace ave::fusion::test
