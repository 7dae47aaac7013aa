#include "fusion/sim/trajectory.hpp"

#include "fusion/sim/random.hpp"
#include "jet.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace ave::fusion::sim {

using detail::Jet;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kGridS = 0.05;     // quadrature grid of the travelled displacement
constexpr double kSlackS = 1e-3;    // state_at accepts this much outside [0, duration]

// 8-point Gauss-Legendre on [-1, 1]: exact for polynomials of degree 15, so over a 50 ms step
// the integral of the (smooth) velocity is exact to rounding.
constexpr std::array<double, 4> kGlX = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                        0.9602898564975363};
constexpr std::array<double, 4> kGlW = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                        0.1012285362903763};

Jet wave(Jet t, double amplitude, double freq_hz, double phase_rad) {
  return amplitude * detail::sin(kTwoPi * freq_hz * t + phase_rad);
}

// A smoothed triangle wave in [-1, 1] with period 2π: asin(k sin x) / asin(k); k -> 1 is the
// triangle, k = 0.95 rounds the turnarounds over about a tenth of the period.
constexpr double kTriK = 0.95;
Jet smooth_triangle(Jet x) { return detail::asin(kTriK * detail::sin(x)) * (1.0 / std::asin(kTriK)); }

struct Attitude {
  Jet yaw;   // clockwise from W's +y (grid north), rad
  Jet tilt;  // rotation about body x after yaw: 90° = screen vertical facing back, 0 = screen up
  Jet roll;  // rotation about body z (the camera axis)
};

struct Vec3Jet {
  Jet x, y, z;
};

} // namespace

std::string_view to_string(Scenario s) {
  switch (s) {
    case Scenario::stationary: return "stationary";
    case Scenario::walk: return "walk";
    case Scenario::pan: return "pan";
    case Scenario::vehicle: return "vehicle";
  }
  return "unknown";
}

Scenario scenario_from_string(std::string_view name) {
  if (name == "stationary" || name == "static") return Scenario::stationary;
  if (name == "walk") return Scenario::walk;
  if (name == "pan") return Scenario::pan;
  if (name == "vehicle") return Scenario::vehicle;
  throw std::invalid_argument("unknown scenario '" + std::string(name) +
                              "' (expected stationary, walk, pan or vehicle)");
}

// The closed-form profiles of each scenario, as jets of time.
struct TrajectoryMotion {
  const Trajectory& tr;

  Jet start_ramp(Jet t, double begin_s, double length_s) const {
    return detail::smootherstep((t - begin_s) * (1.0 / length_s));
  }

  static Jet ramps(const std::vector<Trajectory::Ramp>& list, Jet t) {
    Jet sum = detail::constant(0.0);
    for (const auto& r : list) {
      if (t.v <= r.start_s) break;  // ramps are sorted by start
      sum = sum + r.delta * detail::smootherstep((t - r.start_s) * (1.0 / r.length_s));
    }
    return sum;
  }

  Jet walk_ramp(Jet t) const { return start_ramp(t, 2.0, 2.0); }

  Jet walk_path_heading(Jet t) const {
    const double* ph = tr.phase_;
    return tr.heading0_rad_ + wave(t, 25.0 * kDeg, 1.0 / 70.0, ph[1]) + wave(t, 10.0 * kDeg, 1.0 / 23.0, ph[2]);
  }

  // Velocity whose integral is the travelled path (walk: along the path heading, with the small
  // speed surge of each step; vehicle: along the road, climbing the grade).
  Vec3Jet travel_velocity(Jet t) const {
    if (tr.scenario_ == Scenario::walk) {
      const Jet speed = tr.speed_mps_ * walk_ramp(t) * (1.0 + wave(t, 0.05, tr.step_hz_, tr.phase_[0]));
      const Jet psi = walk_path_heading(t);
      return {speed * detail::sin(psi), speed * detail::cos(psi), detail::constant(0.0)};
    }
    if (tr.scenario_ == Scenario::vehicle) {
      const Jet speed = ramps(tr.speed_ramps_, t);
      const Jet psi = tr.heading0_rad_ + ramps(tr.heading_ramps_, t);
      const Jet grade = wave(t, 0.02, 1.0 / 100.0, tr.phase_[0]);
      return {speed * detail::sin(psi), speed * detail::cos(psi), speed * grade};
    }
    return {detail::constant(0.0), detail::constant(0.0), detail::constant(0.0)};
  }

  // Motion added to the start point and the travelled displacement.
  Vec3Jet offset(Jet t) const {
    const double* ph = tr.phase_;
    switch (tr.scenario_) {
      case Scenario::stationary:
        return {detail::constant(0.0), detail::constant(0.0), detail::constant(0.75)};
      case Scenario::walk: {
        const Jet r = walk_ramp(t);
        const Jet psi = walk_path_heading(t);
        const Jet sway = r * wave(t, 0.015, 0.5 * tr.step_hz_, ph[3]);  // one sway per stride
        // Sway is sideways: along the walker's right, (cos ψ, -sin ψ).
        return {sway * detail::cos(psi), -(sway * detail::sin(psi)), 1.4 + r * wave(t, 0.025, tr.step_hz_, 0.0)};
      }
      case Scenario::pan:
        return {wave(t, 0.004, 0.21, ph[0]), wave(t, 0.004, 0.17, ph[1]), 1.5 + wave(t, 0.003, 0.13, ph[2])};
      case Scenario::vehicle: {
        const Jet speed = ramps(tr.speed_ramps_, t);
        return {detail::constant(0.0), detail::constant(0.0),
                1.2 + speed * wave(t, 0.0001 / 10.0, 13.0, ph[1])};  // vibration grows with speed
      }
    }
    return {};
  }

  Attitude attitude(Jet t) const {
    const double* ph = tr.phase_;
    switch (tr.scenario_) {
      case Scenario::stationary:
        // Tilted 4° about an axis 40° off the phone's, so gravity shows on all three axes.
        return {detail::constant(tr.heading0_rad_), detail::constant(4.0 * kDeg), detail::constant(40.0 * kDeg)};
      case Scenario::walk: {
        const Jet r = walk_ramp(t);
        const double f = tr.step_hz_;
        const Jet yaw = walk_path_heading(t) + r * wave(t, 3.0 * kDeg, 0.5 * f, ph[3]) +
                        wave(t, 0.05 * kDeg, 9.0, ph[4]) + wave(t, 0.3 * kDeg, 0.25, ph[5]);
        const Jet pitch_down = 15.0 * kDeg + r * wave(t, 2.0 * kDeg, f, ph[6]) + wave(t, 0.05 * kDeg, 8.3, ph[7]) +
                               wave(t, 0.4 * kDeg, 0.17, ph[1]);
        const Jet roll = r * wave(t, 2.0 * kDeg, 0.5 * f, ph[5]) + wave(t, 0.05 * kDeg, 10.1, ph[2]);
        return {yaw, 90.0 * kDeg - pitch_down, roll};
      }
      case Scenario::pan: {
        // Mid-sweep rate of A·tri(ω t) is A·ω·k/asin(k); choose ω for 10°/s.
        constexpr double amplitude = 60.0 * kDeg;
        const double omega = (10.0 * kDeg) * std::asin(kTriK) / (kTriK * amplitude);
        // Start at a turnaround (-60°, rate 0) so the sweep begins from rest.
        const Jet sweep = amplitude * smooth_triangle(omega * t - 0.5 * std::numbers::pi);
        const Jet yaw = tr.heading0_rad_ + sweep + wave(t, 0.06 * kDeg, 9.2, ph[3]) + wave(t, 0.4 * kDeg, 0.3, ph[4]);
        const Jet pitch_down = 5.0 * kDeg + wave(t, 0.06 * kDeg, 8.7, ph[5]) + wave(t, 0.5 * kDeg, 0.23, ph[6]);
        const Jet roll = wave(t, 0.05 * kDeg, 10.3, ph[7]) + wave(t, 0.5 * kDeg, 0.19, ph[0]);
        return {yaw, 90.0 * kDeg - pitch_down, roll};
      }
      case Scenario::vehicle: {
        const Jet speed = ramps(tr.speed_ramps_, t);
        const Jet yaw = tr.heading0_rad_ + ramps(tr.heading_ramps_, t) + tr.mount_rad_[0];
        const Jet tilt = (90.0 * kDeg + tr.mount_rad_[1]) + speed * wave(t, 0.08 * kDeg / 10.0, 9.0, ph[4]);
        const Jet roll = tr.mount_rad_[2] + speed * wave(t, 0.05 * kDeg / 10.0, 11.0, ph[3]);
        return {yaw, tilt, roll};
      }
    }
    return {};
  }
};

Trajectory::Trajectory(Scenario scenario, double duration_s, std::uint64_t seed, const Eigen::Vector3d& start_W_m)
    : scenario_(scenario), duration_s_(duration_s), start_W_m_(start_W_m) {
  if (!std::isfinite(duration_s) || duration_s <= 0.0 || duration_s > 86400.0)
    throw std::invalid_argument("trajectory duration must be in (0, 86400] s, got " + std::to_string(duration_s));
  if (!start_W_m.allFinite()) throw std::invalid_argument("trajectory start point is not finite");

  Rng rng(stream_seed(seed, "trajectory"));
  heading0_rad_ = rng.uniform(0.0, kTwoPi);
  for (double& p : phase_) p = rng.uniform(0.0, kTwoPi);
  speed_mps_ = rng.uniform(1.3, 1.5);
  step_hz_ = rng.uniform(1.8, 2.1);

  if (scenario_ == Scenario::vehicle) {
    mount_rad_[0] = rng.uniform(-5.0, 5.0) * kDeg;
    mount_rad_[1] = rng.uniform(-10.0, 5.0) * kDeg;
    mount_rad_[2] = rng.uniform(-3.0, 3.0) * kDeg;
    // The route: a sequence of non-overlapping events, each a smootherstep whose peak rate is
    // 1.875 × its mean, sized so accelerations stay within a car's comfortable limits.
    constexpr double peak = 1.875;
    double t = 3.0, v = 0.0;
    const double end = duration_s + 1.0;
    while (t < end) {
      if (v == 0.0) {
        const double target = rng.uniform(8.0, 16.0);
        const double len = std::max(3.0, peak * target / 2.5);
        speed_ramps_.push_back({t, len, target});
        t += len + rng.uniform(4.0, 10.0);
        v = target;
        continue;
      }
      const double pick = rng.uniform();
      if (pick < 0.45) {
        const double dpsi = (rng.uniform() < 0.5 ? -1.0 : 1.0) * rng.uniform(30.0, 95.0) * kDeg;
        const double len = std::max(3.0, peak * v * std::abs(dpsi) / 3.0);  // lateral ≤ 3 m/s²
        heading_ramps_.push_back({t, len, dpsi});
        t += len + rng.uniform(4.0, 12.0);
      } else if (pick < 0.8) {
        const double target = rng.uniform(8.0, 22.0);
        const double len = std::max(3.0, peak * std::abs(target - v) / 2.0);
        speed_ramps_.push_back({t, len, target - v});
        t += len + rng.uniform(4.0, 12.0);
        v = target;
      } else {
        const double len = std::max(3.0, peak * v / 2.5);
        speed_ramps_.push_back({t, len, -v});
        t += len + rng.uniform(3.0, 8.0);
        v = 0.0;
      }
    }
  }

  if (scenario_ == Scenario::walk || scenario_ == Scenario::vehicle) {
    const TrajectoryMotion motion{*this};
    const auto nodes = static_cast<std::size_t>(std::ceil((duration_s + kSlackS) / kGridS)) + 2;
    displacement_m_.reserve(nodes);
    displacement_m_.push_back(Eigen::Vector3d::Zero());
    for (std::size_t k = 1; k < nodes; ++k) {
      const double a = static_cast<double>(k - 1) * kGridS;
      const double mid = a + 0.5 * kGridS, half = 0.5 * kGridS;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < kGlX.size(); ++i) {
        for (const double sign : {-1.0, 1.0}) {
          const Vec3Jet v = motion.travel_velocity(detail::constant(mid + sign * half * kGlX[i]));
          sum += kGlW[i] * Eigen::Vector3d(v.x.v, v.y.v, v.z.v);
        }
      }
      displacement_m_.push_back(displacement_m_.back() + half * sum);
    }
  }
}

TrajectoryState Trajectory::state_at(double t_s) const {
  if (!(t_s >= -kSlackS && t_s <= duration_s_ + kSlackS))
    throw std::out_of_range("trajectory time " + std::to_string(t_s) + " s is outside [0, " +
                            std::to_string(duration_s_) + "]");
  const TrajectoryMotion motion{*this};
  const Jet t = detail::variable(t_s);

  TrajectoryState s;
  const Vec3Jet off = motion.offset(t);
  s.p_W_m = start_W_m_ + Eigen::Vector3d(off.x.v, off.y.v, off.z.v);
  s.v_W_m_s = Eigen::Vector3d(off.x.d1, off.y.d1, off.z.d1);
  s.a_W_m_s2 = Eigen::Vector3d(off.x.d2, off.y.d2, off.z.d2);

  if (!displacement_m_.empty()) {
    const Vec3Jet v = motion.travel_velocity(t);
    s.v_W_m_s += Eigen::Vector3d(v.x.v, v.y.v, v.z.v);
    s.a_W_m_s2 += Eigen::Vector3d(v.x.d1, v.y.d1, v.z.d1);
    // Displacement: the grid node below t plus the quadrature from that node to t.
    const double node = std::clamp(std::floor(t_s / kGridS), 0.0, static_cast<double>(displacement_m_.size() - 1));
    const double a = node * kGridS;
    const double half = 0.5 * (t_s - a), mid = a + half;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < kGlX.size(); ++i) {
      for (const double sign : {-1.0, 1.0}) {
        const Vec3Jet vi = motion.travel_velocity(detail::constant(mid + sign * half * kGlX[i]));
        sum += kGlW[i] * Eigen::Vector3d(vi.x.v, vi.y.v, vi.z.v);
      }
    }
    s.p_W_m += displacement_m_[static_cast<std::size_t>(node)] + half * sum;
  }

  // R_W_B = Rz(-yaw) · Rx(tilt) · Rz(roll): yaw is clockwise seen from above, so it turns about
  // -z; Rx(90°) stands the phone up (screen facing back, camera forward). Composing quaternions
  // of the angles (rather than converting a matrix) keeps q continuous, with no sign flips.
  const Attitude att = motion.attitude(t);
  const Eigen::Quaterniond q1(Eigen::AngleAxisd(-att.yaw.v, Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond q2(Eigen::AngleAxisd(att.tilt.v, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond q3(Eigen::AngleAxisd(att.roll.v, Eigen::Vector3d::UnitZ()));
  s.q_W_B = (q1 * q2 * q3).normalized();
  // Body rate of a product of rotations: ω_B = R3ᵀR2ᵀ e1 θ̇1 + R3ᵀ e2 θ̇2 + e3 θ̇3.
  const Eigen::Matrix3d R2 = q2.toRotationMatrix(), R3 = q3.toRotationMatrix();
  s.omega_B_rad_s = R3.transpose() * (R2.transpose() * Eigen::Vector3d(0.0, 0.0, -att.yaw.d1)) +
                    R3.transpose() * Eigen::Vector3d(att.tilt.d1, 0.0, 0.0) + Eigen::Vector3d(0.0, 0.0, att.roll.d1);
  return s;
}

} // namespace ave::fusion::sim
