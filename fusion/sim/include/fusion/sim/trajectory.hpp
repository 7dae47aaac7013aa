#pragma once
// Smooth ground-truth motion of a phone in the world frame W (ENU at the anchor, z orthometric;
// CONVENTIONS.md), with position, velocity, acceleration, attitude and body angular rate at any
// time. Velocity, acceleration and angular rate are exact derivatives (forward-mode automatic
// differentiation of closed-form motion profiles); the horizontal position of the walk and the
// vehicle is the integral of their velocity, by 8-point Gauss-Legendre quadrature on a 50 ms grid
// (error far below a micrometre), so position, velocity and acceleration agree.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ave::fusion::sim {

enum class Scenario {
  stationary,  // phone on a table, screen up and slightly tilted; no motion at all
  walk,        // phone held up in portrait, camera forward pitched ~15° down; 1.3–1.5 m/s, ~2 Hz
               // step bounce (±2.5 cm), ~1 Hz sway, slow heading changes; 2 s standing at start
  pan,         // standing; yaw sweeps ±60° at ~10°/s, hand tremor (9 Hz) and drift
  vehicle,     // phone in a dashboard mount; stops, accelerations (≤ 2.5 m/s²), road speeds
               // 8–22 m/s, turns (lateral ≤ 3 m/s²), gentle grades, road vibration; 3 s stopped at start
};

std::string_view to_string(Scenario s);
// Throws std::invalid_argument naming the accepted names ("stationary"/"static", "walk", "pan",
// "vehicle").
Scenario scenario_from_string(std::string_view name);

struct TrajectoryState {
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();       // body origin in W
  Eigen::Vector3d v_W_m_s = Eigen::Vector3d::Zero();     // d/dt p_W
  Eigen::Vector3d a_W_m_s2 = Eigen::Vector3d::Zero();    // d²/dt² p_W (kinematic, gravity not included)
  Eigen::Quaterniond q_W_B = Eigen::Quaterniond::Identity();  // body (Android sensor frame) to W
  Eigen::Vector3d omega_B_rad_s = Eigen::Vector3d::Zero();    // angular rate of B relative to W, in B
};

// One scenario's motion, its randomness (start heading, phases, the vehicle's route) drawn from
// `seed`. The phone's body frame B is Android's: x right, y up along the screen, z out of the
// screen; held in portrait facing the direction of travel, -z_B points forward.
class Trajectory {
public:
  // duration_s > 0 (at most 24 h); start_W_m is the ground point under the phone at t = 0 (the
  // phone is 1.4 m above it walking, 1.5 m panning, 1.2 m in the vehicle, 0.75 m on the table).
  // Throws std::invalid_argument for a non-finite or out-of-range duration or start.
  Trajectory(Scenario scenario, double duration_s, std::uint64_t seed,
             const Eigen::Vector3d& start_W_m = Eigen::Vector3d::Zero());

  // The state at t_s in [0, duration_s]; throws std::out_of_range outside it (1 ms of slack at
  // either end, for numerical differentiation at the edges).
  TrajectoryState state_at(double t_s) const;

  Scenario scenario() const { return scenario_; }
  double duration_s() const { return duration_s_; }

  // A piecewise event of the vehicle's route: a quantity changes by `delta` over [start, start+length]
  // along a quintic smootherstep (C2: acceleration and angular rate stay continuous).
  struct Ramp {
    double start_s = 0.0;
    double length_s = 1.0;
    double delta = 0.0;
  };

private:
  Scenario scenario_;
  double duration_s_;
  Eigen::Vector3d start_W_m_;
  // Profile parameters (meaning depends on the scenario; see trajectory.cpp).
  double heading0_rad_ = 0.0;
  double speed_mps_ = 0.0;
  double step_hz_ = 2.0;
  double phase_[8] = {};
  std::vector<Ramp> speed_ramps_;    // vehicle: m/s
  std::vector<Ramp> heading_ramps_;  // vehicle: rad
  double mount_rad_[3] = {};         // vehicle: mount yaw, pitch (up), roll offsets
  // Walk and vehicle: the integral of the travel velocity from 0 to each node of a 50 ms grid.
  std::vector<Eigen::Vector3d> displacement_m_;

  friend struct TrajectoryMotion;
};

} // namespace ave::fusion::sim
