// Trajectories: velocity, acceleration and angular rate are the derivatives of position, velocity
// and attitude (central differences against the analytic values), and each scenario moves the
// way it says.
#include "fusion/sim/random.hpp"
#include "fusion/sim/trajectory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ave::fusion::sim {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// The rotation vector of q (angle * axis), for q near identity.
Eigen::Vector3d log_map(const Eigen::Quaterniond& q) {
  const Eigen::AngleAxisd aa(q.w() < 0 ? Eigen::Quaterniond(-q.coeffs()) : q);
  return aa.angle() * aa.axis();
}

class TrajectoryDerivatives : public ::testing::TestWithParam<Scenario> {};

TEST_P(TrajectoryDerivatives, MatchCentralDifferences) {
  const double duration = GetParam() == Scenario::vehicle ? 240.0 : 90.0;
  const Trajectory tr(GetParam(), duration, 3, Eigen::Vector3d(10.0, -20.0, 5.0));
  Rng rng(99);
  constexpr double h = 5e-4;
  double max_v = 0, max_a = 0, max_w = 0;
  for (int i = 0; i < 400; ++i) {
    const double t = rng.uniform(h, duration - h);
    const TrajectoryState s = tr.state_at(t), sm = tr.state_at(t - h), sp = tr.state_at(t + h);
    const Eigen::Vector3d v_num = (sp.p_W_m - sm.p_W_m) / (2 * h);
    const Eigen::Vector3d a_num = (sp.v_W_m_s - sm.v_W_m_s) / (2 * h);
    // Body rate: q(t+h) = q(t-h) ⊗ exp(ω 2h) to second order.
    const Eigen::Vector3d w_num = log_map(sm.q_W_B.conjugate() * sp.q_W_B) / (2 * h);
    max_v = std::max(max_v, (v_num - s.v_W_m_s).norm());
    max_a = std::max(max_a, (a_num - s.a_W_m_s2).norm());
    max_w = std::max(max_w, (w_num - s.omega_B_rad_s).norm());
    ASSERT_NEAR(s.q_W_B.norm(), 1.0, 1e-12);
  }
  // Truncation error of a central difference ~ h²/6 × the next derivative (step bounce, 13 Hz
  // vibration, 9 Hz tremor): well under these bounds; a wrong derivative is off by far more.
  EXPECT_LT(max_v, 1e-4) << to_string(GetParam());
  EXPECT_LT(max_a, 2e-3) << to_string(GetParam());
  EXPECT_LT(max_w, 2e-4) << to_string(GetParam());
}

INSTANTIATE_TEST_SUITE_P(AllScenarios, TrajectoryDerivatives,
                         ::testing::Values(Scenario::stationary, Scenario::walk, Scenario::pan, Scenario::vehicle),
                         [](const auto& param_info) { return std::string(to_string(param_info.param)); });

TEST(Trajectory, StationaryDoesNotMove) {
  const Trajectory tr(Scenario::stationary, 10.0, 1);
  const TrajectoryState a = tr.state_at(0.0), b = tr.state_at(7.3);
  EXPECT_EQ(a.p_W_m, b.p_W_m);
  EXPECT_EQ(b.v_W_m_s, Eigen::Vector3d::Zero());
  EXPECT_EQ(b.a_W_m_s2, Eigen::Vector3d::Zero());
  EXPECT_EQ(b.omega_B_rad_s, Eigen::Vector3d::Zero());
  // Screen up: body z within a few degrees of W's up.
  EXPECT_GT((b.q_W_B * Eigen::Vector3d::UnitZ()).z(), std::cos(5.0 / kRadToDeg));
}

TEST(Trajectory, WalkIsAPhoneHeldUpAtWalkingSpeed) {
  const Trajectory tr(Scenario::walk, 120.0, 5);
  EXPECT_EQ(tr.state_at(1.0).v_W_m_s.norm(), 0.0);  // standing still first
  double speed_sum = 0, vz_max = 0;
  int n = 0;
  for (double t = 10.0; t < 120.0; t += 0.01, ++n) {
    const TrajectoryState s = tr.state_at(t);
    speed_sum += s.v_W_m_s.head<2>().norm();
    vz_max = std::max(vz_max, std::abs(s.v_W_m_s.z()));
    const Eigen::Vector3d camera = s.q_W_B * -Eigen::Vector3d::UnitZ();  // -z_B: the back camera
    const Eigen::Vector3d up_B = s.q_W_B * Eigen::Vector3d::UnitY();
    const double pitch_deg = std::asin(camera.z()) * kRadToDeg;
    ASSERT_GT(pitch_deg, -20.0);  // slightly down, ~15°
    ASSERT_LT(pitch_deg, -9.0);
    ASSERT_GT(up_B.z(), 0.9);  // portrait: the screen's up is W's up
    // The camera looks where the walker goes (within the sway's yaw).
    const Eigen::Vector2d dir = s.v_W_m_s.head<2>().normalized();
    ASSERT_GT(dir.dot(camera.head<2>().normalized()), std::cos(15.0 / kRadToDeg));
  }
  EXPECT_NEAR(speed_sum / n, 1.4, 0.12);
  EXPECT_GT(vz_max, 0.2);  // step bounce: 2.5 cm at ~2 Hz is ~0.3 m/s vertical
  EXPECT_LT(vz_max, 0.45);
}

TEST(Trajectory, PanSweepsSixtyDegreesEachWayOfCentreAtAboutTenDegreesPerSecond) {
  const Trajectory tr(Scenario::pan, 120.0, 2);
  double yaw_rate_max = 0;
  double min_rel = 1e9, max_rel = -1e9;
  const Eigen::Vector3d cam0 = tr.state_at(0.0).q_W_B * -Eigen::Vector3d::UnitZ();
  const double yaw0 = std::atan2(cam0.x(), cam0.y());
  for (double t = 0.0; t < 120.0; t += 0.02) {
    const TrajectoryState s = tr.state_at(t);
    ASSERT_LT((s.p_W_m - tr.state_at(0.0).p_W_m).norm(), 0.02);  // standing
    const Eigen::Vector3d cam = s.q_W_B * -Eigen::Vector3d::UnitZ();
    double rel = std::atan2(cam.x(), cam.y()) - yaw0;
    rel = std::remainder(rel, 2 * std::numbers::pi) * kRadToDeg;
    min_rel = std::min(min_rel, rel);
    max_rel = std::max(max_rel, rel);
    yaw_rate_max = std::max(yaw_rate_max, std::abs((s.q_W_B * s.omega_B_rad_s).z()) * kRadToDeg);
  }
  // It starts at one end of the sweep: 120° end to end (the drift adds a little).
  EXPECT_NEAR(min_rel, 0.0, 2.0);
  EXPECT_NEAR(max_rel - min_rel, 120.0, 3.0);
  EXPECT_GT(yaw_rate_max, 9.0);
  EXPECT_LT(yaw_rate_max, 15.0);  // 10°/s plus the tremor's 3.5°/s
}

TEST(Trajectory, VehicleDrivesAtRoadSpeedsWithinComfortableAccelerations) {
  const Trajectory tr(Scenario::vehicle, 600.0, 8);
  EXPECT_EQ(tr.state_at(2.0).v_W_m_s.norm(), 0.0);  // parked first
  double v_max = 0, a_max = 0, yaw_turned = 0;
  for (double t = 0.0; t < 600.0; t += 0.05) {
    const TrajectoryState s = tr.state_at(t);
    v_max = std::max(v_max, s.v_W_m_s.norm());
    a_max = std::max(a_max, s.a_W_m_s2.head<2>().norm());
    yaw_turned += std::abs((s.q_W_B * s.omega_B_rad_s).z()) * 0.05;
  }
  EXPECT_GT(v_max, 12.0);
  EXPECT_LT(v_max, 22.5);
  EXPECT_LT(a_max, 3.6);
  EXPECT_GT(a_max, 1.0);
  EXPECT_GT(yaw_turned * kRadToDeg, 180.0);  // it turned corners
}

TEST(Trajectory, SeedsChangeTheMotionAndInvalidInputIsRejected) {
  EXPECT_NE(Trajectory(Scenario::walk, 30, 1).state_at(20).p_W_m, Trajectory(Scenario::walk, 30, 2).state_at(20).p_W_m);
  EXPECT_THROW(Trajectory(Scenario::walk, 0.0, 1), std::invalid_argument);
  EXPECT_THROW(Trajectory(Scenario::walk, std::nan(""), 1), std::invalid_argument);
  const Trajectory tr(Scenario::pan, 5.0, 1);
  EXPECT_THROW((void)tr.state_at(5.1), std::out_of_range);
  EXPECT_THROW((void)tr.state_at(-0.1), std::out_of_range);
  EXPECT_EQ(scenario_from_string("static"), Scenario::stationary);
  EXPECT_THROW((void)scenario_from_string("run"), std::invalid_argument);
}

} // namespace
} // namespace ave::fusion::sim
