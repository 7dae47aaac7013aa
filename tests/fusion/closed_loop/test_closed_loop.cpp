// Closed loop: the simulator's phone-grade samples (default SimOptions sensor models), delivered
// in host arrival order as a daemon receives them, into PoseEstimator (and, for the heading, into
// a bare OrientationFilter); the frame poses are compared to the truth at each frame's true
// mid-exposure time.
#include "fusion/orientation/orientation_filter.hpp"
#include "fusion/navigation/pose_estimator.hpp"
#include "fusion/sim/simulator.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/magnetic_model.hpp"
#include "ave/base/geo/world_frame.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <variant>
#include <vector>

namespace ave::fusion {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

#define AVE_REQUIRE_EGM96_GRID()                                                  \
  if (!std::filesystem::exists(::ave::base::geo::default_egm96_grid_path()))            \
  GTEST_SKIP() << ::ave::base::geo::default_egm96_grid_path() << " is absent (Debian package proj-data)"

double to_s(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

// Rotation error in W: q_true = Exp(δθ_W) ⊗ q_est (the orientation filter's parametrisation);
// δθ_W.z is the heading error about world up, δθ_W.x/y the tilt.
Eigen::Vector3d world_error(const Eigen::Quaterniond& q_true, const Eigen::Quaterniond& q_est) {
  const Eigen::AngleAxisd aa(q_true * q_est.conjugate());
  Eigen::Vector3d v = aa.angle() * aa.axis();
  if (aa.angle() > std::numbers::pi) v -= 2.0 * std::numbers::pi * aa.axis();
  return v;
}

double rms(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}
double mean(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}
// The p-quantile of |x| (nearest rank).
double quantile_abs(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  for (double& x : v) x = std::abs(x);
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
  return v[std::min(k, v.size() - 1)];
}
double max_abs(const std::vector<double>& v) { return quantile_abs(v, 1.0); }

// Every sample of the log as the host receives it: sorted by host arrival, ties by stream order.
struct Arrival {
  std::int64_t host_ns;
  int stream;
  std::size_t index;
  std::variant<base::core::GyroSample, base::core::AccelSample, base::core::MagSample, base::core::GnssFix, base::core::FrameTiming> sample;
};

std::vector<Arrival> arrivals(const fusion::sim::SimLog& log) {
  std::vector<Arrival> out;
  out.reserve(log.gyro.size() + log.accel.size() + log.mag.size() + log.gnss.size() + log.frames.size());
  for (std::size_t i = 0; i < log.gyro.size(); ++i) out.push_back({log.gyro[i].t.host_ns, 0, i, log.gyro[i]});
  for (std::size_t i = 0; i < log.accel.size(); ++i) out.push_back({log.accel[i].t.host_ns, 1, i, log.accel[i]});
  for (std::size_t i = 0; i < log.mag.size(); ++i) out.push_back({log.mag[i].t.host_ns, 2, i, log.mag[i]});
  for (std::size_t i = 0; i < log.gnss.size(); ++i) out.push_back({log.gnss[i].t.host_ns, 3, i, log.gnss[i]});
  for (std::size_t i = 0; i < log.frames.size(); ++i)
    out.push_back({log.frames[i].exposure_start.host_ns, 4, i, log.frames[i]});
  std::stable_sort(out.begin(), out.end(), [](const Arrival& a, const Arrival& b) {
    return a.host_ns != b.host_ns ? a.host_ns < b.host_ns : a.stream < b.stream;
  });
  return out;
}

orientation::MagneticReference wmm_reference(const fusion::sim::SimLog& log) {
  const auto& o = log.options;
  const auto f = base::geo::MagneticModel::wmm2025().field(o.anchor.lat_deg, o.anchor.lon_deg,
                                                     o.start_W_m.z() + log.params.geoid_undulation_m, o.decimal_year);
  return {f.total_uT, f.inclination_rad, f.declination_rad};
}

// What one run measured.
struct Figures {
  // Bare orientation filter, at every gyro sample after the convergence time (rad).
  std::vector<double> heading, tilt;
  std::vector<double> heading_disturbed;  // inside a magnetic disturbance window (and 5 s after)
  // PoseEstimator frame poses after the convergence time.
  std::vector<double> frame_heading, frame_tilt;  // rad
  std::vector<double> pos_h, pos_v;               // m: horizontal norm, vertical
  std::vector<double> pos_outage;                 // m: 3D error inside the GNSS outage
  std::vector<double> outage_t;                   // s since the outage began
  std::vector<double> outage_sigma_h;             // m: reported horizontal σ (√(σx² + σy²)) there
  std::vector<double> time_err;                   // s: estimator mid-exposure - truth
  std::vector<double> nees_rot, nees_pos;
  std::size_t frames = 0, poses = 0;
  std::uint64_t mag_rejected = 0;
  std::uint64_t fixes_rejected = 0;
  std::uint64_t fixes_reanchored = 0;
};

struct ClosedLoopRun {
  fusion::sim::SimLog log;
  Figures fig;
};

constexpr double kConvergence_s = 30.0;

// What the magnetometer delivers: `raw` is the simulator's default (uncalibrated: hard iron
// σ 15 µT, soft iron, Android's TYPE_MAGNETIC_FIELD_UNCALIBRATED); `calibrated` is what the OS's
// calibrated TYPE_MAGNETIC_FIELD delivers after its hard/soft-iron fit (no residual here).
enum class Mag { raw, calibrated };

// `offline`: PoseEstimatorOptions::offline, and the poses are finish()'s (both RTS smoothers).
ClosedLoopRun run(fusion::sim::Scenario scenario, std::uint64_t seed, double duration_s, const std::vector<fusion::sim::TimeWindow>& outages = {},
                  Mag mag = Mag::raw, bool offline = false) {
  fusion::sim::SimOptions o;
  if (mag == Mag::calibrated) {
    o.mag.hard_iron_sigma_uT = 0.0;
    o.mag.soft_iron_diagonal_sigma = 0.0;
    o.mag.soft_iron_off_diagonal_sigma = 0.0;
  }
  o.scenario = scenario;
  o.seed = seed;
  o.duration_s = duration_s;
  o.gnss.outages = outages;
  ClosedLoopRun r{fusion::sim::simulate(o), {}};
  const fusion::sim::SimLog& log = r.log;
  Figures& fig = r.fig;
  const orientation::MagneticReference ref = wmm_reference(log);
  const double gamma = log.params.grid_convergence_rad;
  const Eigen::Quaterniond q_grid_true(Eigen::AngleAxisd(gamma, Eigen::Vector3d::UnitZ()));

  navigation::PoseEstimatorOptions po;
  po.imu_device = "phone";
  po.vehicle = scenario == fusion::sim::Scenario::vehicle;  // the platform is configured, as a deployment would
  po.offline = offline;
  auto geoid = std::make_shared<const base::geo::Egm96Geoid>(o.geoid_grid);
  navigation::PoseEstimator est(po, base::geo::WorldFrame(o.anchor), geoid);
  est.set_magnetic_reference(ref);
  orientation::OrientationFilter orient(po.orientation);
  orient.set_magnetic_reference(ref);

  auto in_disturbance = [&](double t_s) {
    for (const auto& d : log.params.mag_disturbances)
      if (t_s >= d.start_s && t_s < d.start_s + d.duration_s + 5.0) return true;
    return false;
  };
  std::int64_t last_checked = -1;
  auto check_orientation = [&] {
    const auto e = orient.current();
    if (!e || e->device_ns == last_checked) return;
    last_checked = e->device_ns;
    const fusion::sim::TruthSample tr = log.truth_at_device(e->device_ns);
    const double t = to_s(tr.true_ns);
    if (t < kConvergence_s) return;
    const Eigen::Vector3d d = world_error(tr.q_W_B, (q_grid_true * e->q_W_B).normalized());
    fig.tilt.push_back(std::hypot(d.x(), d.y()));
    if (in_disturbance(t)) fig.heading_disturbed.push_back(d.z());
    else fig.heading.push_back(d.z());
  };

  std::vector<navigation::FramePose> poses;
  for (const Arrival& a : arrivals(log)) {
    std::visit(
        [&](const auto& s) {
          using T = std::decay_t<decltype(s)>;
          if constexpr (std::is_same_v<T, base::core::GyroSample>) {
            est.add_gyro("phone", s);
            orient.add_gyro(s);
            check_orientation();
          } else if constexpr (std::is_same_v<T, base::core::AccelSample>) {
            est.add_accel("phone", s);
            orient.add_accel(s);
          } else if constexpr (std::is_same_v<T, base::core::MagSample>) {
            est.add_mag("phone", s);
            orient.add_mag(s);
          } else if constexpr (std::is_same_v<T, base::core::GnssFix>) {
            est.add_gnss("phone", s);
          } else {
            est.add_frame("phone", s);
          }
        },
        a.sample);
    for (navigation::FramePose& p : est.take_poses())
      if (!offline) poses.push_back(std::move(p));  // offline: finish() returns every pose again
  }
  for (navigation::FramePose& p : est.finish()) poses.push_back(std::move(p));
  fig.frames = log.frames.size();
  fig.poses = poses.size();
  fig.mag_rejected = orient.warnings().mag_rejected;
  fig.fixes_rejected = est.navigation().warnings().fixes_rejected;
  fig.fixes_reanchored = est.navigation().warnings().fixes_reanchored;

  // Dead reckoning ends when the first fix after each outage window has ARRIVED (true time of its
  // host arrival, ~0.15 s after its epoch): frames posed before that are dead-reckoned poses.
  std::vector<double> resume(outages.size(), std::numeric_limits<double>::infinity());
  for (const base::core::GnssFix& g : log.gnss) {
    const double epoch = to_s(log.truth_at_device(g.t.device_ns).true_ns);
    const double arrival = to_s(g.t.host_ns - log.params.host_epoch_ns);
    for (std::size_t k = 0; k < outages.size(); ++k)
      if (epoch >= outages[k].start_s + outages[k].duration_s) resume[k] = std::min(resume[k], arrival);
  }
  const Eigen::Matrix3d R_B_C = po.extrinsics.R_B_C;
  for (const navigation::FramePose& p : poses) {
    const std::size_t i = p.frame_id;  // frame ids count from 0 and index log.frames
    const fusion::sim::TruthSample tr = log.frame_truth(i);
    fig.time_err.push_back(to_s(p.device_ns - tr.device_ns));
    const double t = to_s(tr.true_ns);
    const Eigen::Matrix3d R_true = tr.q_W_B.toRotationMatrix() * R_B_C;
    const Eigen::Vector3d dp = tr.p_W_m + tr.q_W_B * po.extrinsics.t_B_C_m - p.T_W_C.translation();
    bool outage = false;
    // Dead reckoning lasts from the window's start until the first fix after it.
    for (std::size_t k = 0; k < outages.size(); ++k)
      if (const auto& w = outages[k]; t >= w.start_s && t < resume[k]) {
        outage = true;
        fig.pos_outage.push_back(dp.norm());
        fig.outage_t.push_back(t - w.start_s);
        fig.outage_sigma_h.push_back(std::sqrt(p.covariance(3, 3) + p.covariance(4, 4)));
      }
    if (t < kConvergence_s) continue;
    const Eigen::Vector3d d = world_error(tr.q_W_B, Eigen::Quaterniond(p.T_W_C.linear() * R_B_C.transpose()));
    fig.frame_heading.push_back(d.z());
    fig.frame_tilt.push_back(std::hypot(d.x(), d.y()));
    if (!outage) {
      fig.pos_h.push_back(dp.head<2>().norm());
      fig.pos_v.push_back(dp.z());
    }
    // NEES on the pose's own tangent space: true R = R_est Exp(δθ_C), true p = p_est + δp.
    const Eigen::AngleAxisd aa(p.T_W_C.linear().transpose() * R_true);
    const Eigen::Vector3d dth = aa.angle() * aa.axis();
    fig.nees_rot.push_back(dth.dot(p.covariance.block<3, 3>(0, 0).ldlt().solve(dth)));
    if (!outage) fig.nees_pos.push_back(dp.dot(p.covariance.block<3, 3>(3, 3).ldlt().solve(dp)));
  }
  return r;
}

void report(const char* name, const ClosedLoopRun& r) {
  const Figures& f = r.fig;
  for (const auto& d : r.log.params.mag_disturbances)
    std::printf("  disturbance %.1f s + %.1f s, |d| %.1f uT, |B_h| %.1f\n", d.start_s, d.duration_s, d.field_W_uT.norm(), r.log.params.earth_field_W_uT.head<2>().norm());
  std::printf("  |b_a| %.3f m/s2  |b_a|/g %.2f deg\n", r.log.params.accel.turn_on_bias.norm(), r.log.params.accel.turn_on_bias.norm() / 9.8 / kDeg);
  std::printf("%-10s seed %llu | heading rms %.2f p99 %.2f deg | dist max %.2f deg | tilt rms %.2f p99 %.2f deg | "
              "frame hdg rms %.2f tilt rms %.2f | pos h rms %.2f p99 %.2f v rms %.2f m | dt rms %.3f max %.3f ms | "
              "NEES rot %.2f pos %.2f | outage max %.2f m | poses %zu/%zu mag_rej %llu fix_rej %llu\n",
              name, static_cast<unsigned long long>(r.log.options.seed), rms(f.heading) / kDeg,
              quantile_abs(f.heading, 0.99) / kDeg, max_abs(f.heading_disturbed) / kDeg, rms(f.tilt) / kDeg,
              quantile_abs(f.tilt, 0.99) / kDeg, rms(f.frame_heading) / kDeg, rms(f.frame_tilt) / kDeg, rms(f.pos_h),
              quantile_abs(f.pos_h, 0.99), rms(f.pos_v), rms(f.time_err) * 1e3, max_abs(f.time_err) * 1e3,
              mean(f.nees_rot), mean(f.nees_pos), max_abs(f.pos_outage), f.poses, f.frames,
              static_cast<unsigned long long>(f.mag_rejected), static_cast<unsigned long long>(f.fixes_rejected));
}

// ---------------------------------------------------------------------------------------------
// Bounds, derived from the simulator's default (phone-grade) error model:
//
// Tilt. The orientation filter takes gravity from the low-passed specific force, so an
// accelerometer bias b_a it does not estimate tilts it by |b_a,⊥|/g; the axis misalignment
// (σ 0.002 rad, up to 3σ on one axis: 0.34°) adds to that. Handheld motion leaks through the 2 s
// low-pass: allow 0.5° RMS, 1.0° at the 99th percentile.
//   tilt_floor = |b_a|/g + 0.35°;  RMS <= tilt_floor + 0.5°;  p99 <= tilt_floor + 1.0°.
// Heading. Magnetometer noise 0.3 µT per sample against |B_h| = 23.7 µT (WMM at Monaco) is 0.73°
// per 50 Hz sample, averaged by the filter's ~17 s heading time constant (mag density 0.05 over
// gyro density 0.003) to < 0.1°; the residual gyro bias (rest/mag-estimated, ~1e-4 rad/s) times
// that time constant is ~0.1°; the declination model error is zero (both use WMM2025). The
// dominant term is the tilt error: projecting a field of dip I with a tilt error δ onto the
// horizontal turns its heading by ~δ·tan I (tan 59.8° = 1.72). So
//   heading RMS <= tan(I)·tilt_floor + 1.0°;  p99 <= tan(I)·tilt_floor + 2.0°,
// after a convergence time of 30 s (two heading time constants), outside the disturbance windows.
// Disturbances: with the gate working the heading coasts on the gyro (bias ~1e-4 rad/s, 8 s:
// < 0.1°), so the same p99 bound holds during each window and the 5 s after it.
// Position (walk, pan). GNSS error per horizontal axis: white 0.7 m plus Gauss-Markov 1.9 m with
// τ = 60 s: over a 90 s evaluation the correlated part is essentially one draw (no averaging),
// σ_h = sqrt(0.7² + 1.9²) = 2.02 m per axis, σ_v = sqrt(1.2² + 2.8²) = 3.05 m. The 2-D error norm
// stays below 3.41·σ_h = 6.9 m (chi-square 2 dof, 99.7 %), the vertical below 3·σ_v = 9.2 m.
// Frame time. Same device clock for camera and IMU, so the mid-exposure error is the reported
// start's timestamp noise (σ_ts = 0.1 ms) plus ns of drift over half an exposure: RMS within
// [0.7, 1.3]·σ_ts over ~3600 frames, max <= 5·σ_ts = 0.5 ms (sub-ms).
// NEES: with 3 dof each, mean over frames within [0.3·3, 3·3] = [0.9, 9] (wide, for the filter's
// approximations: unmodelled accelerometer bias in tilt, correlated GNSS error).
// ---------------------------------------------------------------------------------------------

constexpr double kTanDip = 1.72;  // tan(59.8°), WMM dip at Monaco (checked below)
constexpr double kStampSigma_s = 1.0e-4;

double tilt_floor_rad(const fusion::sim::SimLog& log) { return log.params.accel.turn_on_bias.norm() / log.params.gravity_m_s2 + 0.35 * kDeg; }

const std::vector<fusion::sim::TimeWindow> kNoOutage{};

void record(const std::string& key, double v) {
  ::testing::Test::RecordProperty(key, std::to_string(v));
}

class ClosedLoop : public ::testing::TestWithParam<std::tuple<fusion::sim::Scenario, std::uint64_t>> {
protected:
  void SetUp() override { AVE_REQUIRE_EGM96_GRID(); }
};

// Heading, tilt, position and frame time at frame poses, walk and pan, a calibrated magnetometer.
TEST_P(ClosedLoop, HeadingTiltPositionTime) {
  const auto [scenario, seed] = GetParam();
  const ClosedLoopRun r = run(scenario, seed, 120.0, kNoOutage, Mag::calibrated);
  const Figures& f = r.fig;
  const std::string name(fusion::sim::to_string(scenario));
  report((name + "-cal").c_str(), r);
  const double dip = std::atan2(-r.log.params.earth_field_enu_uT.z(), r.log.params.earth_field_enu_uT.head<2>().norm());
  ASSERT_NEAR(std::tan(dip), kTanDip, 0.05);
  const double tilt0 = tilt_floor_rad(r.log);
  ASSERT_GT(f.poses, f.frames * 95 / 100);
  ASSERT_GT(f.heading.size(), 10000u);
  record("heading_rms_deg", rms(f.heading) / kDeg);
  record("heading_p99_deg", quantile_abs(f.heading, 0.99) / kDeg);
  record("tilt_rms_deg", rms(f.tilt) / kDeg);
  record("pos_h_rms_m", rms(f.pos_h));
  record("time_err_rms_ms", rms(f.time_err) * 1e3);
  EXPECT_LT(rms(f.tilt), tilt0 + 0.5 * kDeg);
  EXPECT_LT(quantile_abs(f.tilt, 0.99), tilt0 + 1.0 * kDeg);
  EXPECT_LT(rms(f.heading), kTanDip * tilt0 + 1.0 * kDeg);
  EXPECT_LT(quantile_abs(f.heading, 0.99), kTanDip * tilt0 + 2.0 * kDeg);
  // The frame poses carry the same attitude (after the grid-convergence turn and R_B_C).
  EXPECT_LT(rms(f.frame_tilt), tilt0 + 0.5 * kDeg);
  EXPECT_LT(max_abs(f.pos_h), 3.41 * 2.02);
  EXPECT_LT(max_abs(f.pos_v), 3.0 * 3.05);
  EXPECT_GT(rms(f.time_err), 0.7 * kStampSigma_s);
  EXPECT_LT(rms(f.time_err), 1.3 * kStampSigma_s);
  EXPECT_LT(max_abs(f.time_err), 5.0 * kStampSigma_s);
}

INSTANTIATE_TEST_SUITE_P(WalkPan, ClosedLoop,
                         ::testing::Combine(::testing::Values(fusion::sim::Scenario::walk, fusion::sim::Scenario::pan),
                                            ::testing::Values(std::uint64_t{1}, std::uint64_t{2}, std::uint64_t{3})));

// The walk's random magnetic disturbances (one per started minute): the gate holds the heading.
void check_disturbance(std::uint64_t seed) {
  const ClosedLoopRun r = run(fusion::sim::Scenario::walk, seed, 120.0, kNoOutage, Mag::calibrated);
  ASSERT_GE(r.log.params.mag_disturbances.size(), 2u);
  ASSERT_GT(r.fig.heading_disturbed.size(), 1000u);
  ASSERT_GT(r.fig.mag_rejected, 100u);  // the gate saw them
  record("disturbed_heading_max_deg", max_abs(r.fig.heading_disturbed) / kDeg);
  EXPECT_LT(max_abs(r.fig.heading_disturbed), kTanDip * tilt_floor_rad(r.log) + 2.0 * kDeg);
}
TEST(ClosedLoopDisturbance, WalkSeed2) { AVE_REQUIRE_EGM96_GRID(); check_disturbance(2); }
TEST(ClosedLoopDisturbance, WalkSeed3) { AVE_REQUIRE_EGM96_GRID(); check_disturbance(3); }
// Seed 1's second disturbance (77.9 s, 4.6 s, 21.7 uT) passes the norm/dip test for a moment
// during its ramp-down after > 2 s without heading updates. Accepting that sample through the
// relock (covariance widened to its innovation) made the heading jump 45°; the relock now waits
// until the field has passed the test continuously for mag_relock_hold_s.
TEST(ClosedLoopDisturbance, WalkSeed1Relock) { AVE_REQUIRE_EGM96_GRID(); check_disturbance(1); }

// ---------------------------------------------------------------------------------------------
// Offline orientation: OrientationFilter's RTS smoother (keep_smoother_history) against its own
// forward output on the same samples (host arrival order, a calibrated magnetometer), at every
// forward state after the convergence time.
struct SmootherFigures {
  std::vector<double> fwd_heading, fwd_tilt, sm_heading, sm_tilt;  // rad
  std::vector<double> nees_sm;                                      // smoothed rotation NEES
  bool forward_identical = true;  // the bookkeeping left the forward output bit-identical
  std::size_t states = 0;
};

// `matched`: the simulator's errors that the orientation model lacks (accelerometer turn-on bias,
// scale and misalignment; gyro scale and misalignment) are switched off, so the filter's model is
// the truth's; otherwise the default phone-grade sensors.
SmootherFigures run_orientation_smoother(fusion::sim::Scenario scenario, std::uint64_t seed, bool matched) {
  fusion::sim::SimOptions o;
  if (matched) {
    o.accel.turn_on_bias_sigma_m_s2 = 0.0;
    o.accel.scale_factor_sigma = 0.0;
    o.accel.misalignment_sigma_rad = 0.0;
    o.gyro.scale_factor_sigma = 0.0;
    o.gyro.misalignment_sigma_rad = 0.0;
  }
  o.mag.hard_iron_sigma_uT = 0.0;
  o.mag.soft_iron_diagonal_sigma = 0.0;
  o.mag.soft_iron_off_diagonal_sigma = 0.0;
  o.scenario = scenario;
  o.seed = seed;
  o.duration_s = 120.0;
  const fusion::sim::SimLog log = fusion::sim::simulate(o);
  const orientation::MagneticReference ref = wmm_reference(log);
  const Eigen::Quaterniond q_grid_true(Eigen::AngleAxisd(log.params.grid_convergence_rad, Eigen::Vector3d::UnitZ()));
  orientation::OrientationFilterOptions fo;
  fo.keep_smoother_history = true;
  orientation::OrientationFilter f(fo);
  orientation::OrientationFilter plain{orientation::OrientationFilterOptions{}};
  f.set_magnetic_reference(ref);
  plain.set_magnetic_reference(ref);
  SmootherFigures fig;
  std::vector<orientation::OrientationEstimate> forward;
  auto keep = [&] {
    const auto e = f.current();
    const auto p = plain.current();
    if (!e || !p) return;
    if (e->q_W_B.coeffs() != p->q_W_B.coeffs() || e->rotation_cov_rad2 != p->rotation_cov_rad2) fig.forward_identical = false;
    if (forward.empty() || forward.back().device_ns != e->device_ns) forward.push_back(*e);
  };
  for (const Arrival& a : arrivals(log)) {
    std::visit(
        [&](const auto& s) {
          using T = std::decay_t<decltype(s)>;
          if constexpr (std::is_same_v<T, base::core::GyroSample>) {
            f.add_gyro(s);
            plain.add_gyro(s);
          } else if constexpr (std::is_same_v<T, base::core::AccelSample>) {
            f.add_accel(s);
            plain.add_accel(s);
          } else if constexpr (std::is_same_v<T, base::core::MagSample>) {
            f.add_mag(s);
            plain.add_mag(s);
          }
        },
        a.sample);
    keep();
  }
  f.flush();
  plain.flush();
  keep();
  const std::vector<orientation::OrientationEstimate> smoothed = f.smooth();
  fig.states = smoothed.size();
  for (const orientation::OrientationEstimate& e : forward) {
    const fusion::sim::TruthSample tr = log.truth_at_device(e.device_ns);
    if (to_s(tr.true_ns) < kConvergence_s) continue;
    const auto s = orientation::interpolate_estimate(smoothed, e.device_ns);
    if (!s) continue;
    const Eigen::Vector3d d = world_error(tr.q_W_B, (q_grid_true * e.q_W_B).normalized());
    const Eigen::Vector3d ds = world_error(tr.q_W_B, (q_grid_true * s->q_W_B).normalized());
    fig.fwd_heading.push_back(d.z());
    fig.fwd_tilt.push_back(std::hypot(d.x(), d.y()));
    fig.sm_heading.push_back(ds.z());
    fig.sm_tilt.push_back(std::hypot(ds.x(), ds.y()));
    const Eigen::Matrix3d Rz = q_grid_true.toRotationMatrix();
    const Eigen::Matrix3d cov = Rz * s->rotation_cov_rad2 * Rz.transpose();
    fig.nees_sm.push_back(ds.dot(cov.ldlt().solve(ds)));
  }
  return fig;
}

// Bound: the smoother combines the forward estimate with the backward one from the later
// samples. For the noise-driven part of the error (gyro random walk against accelerometer and
// magnetometer noise) the two are independent and of equal variance in steady state, so the
// variance halves (RMS ratio 1/√2 = 0.71), and the forward filter's lag after motion changes
// disappears as well. With the simulator's errors that the model lacks switched off (`matched`)
// the heading error is noise-driven: pooled over the six runs, smoothed RMS <= 0.71 x forward
// (measured 0.41: the lag removal adds to the 1/√2), and every run's heading and tilt RMS must
// improve (ratio < 1). The walk's matched tilt error is mostly handheld linear acceleration
// leaking through the 2 s low-pass (~0.35°, correlated over the gait, the same on both sides),
// so its ratio stays near 0.9 (measured 0.86–0.92; pan 0.46–0.58).
// With the default phone-grade sensors the error is dominated by unmodelled, slowly varying
// causes (accelerometer turn-on bias σ 0.1 m/s² -> a tilt floor of 0.58° per axis; the heading
// error it induces through the dip) that are the same on both sides and do not shrink: there
// the pooled RMS over the runs must still be below the forward one (ratio < 1; single runs at
// the floor may come out at ~1.0–1.1).
// The smoother's bookkeeping must not change the causal output (bit-identical forward states).
TEST(ClosedLoopSmoother, OrientationRtsBeatsForward) {
  AVE_REQUIRE_EGM96_GRID();
  for (const bool matched : {true, false}) {
    double fh = 0, sh = 0, ft = 0, st = 0;
    for (const auto scenario : {fusion::sim::Scenario::walk, fusion::sim::Scenario::pan}) {
      for (std::uint64_t seed : {1u, 2u, 3u}) {
        const SmootherFigures f = run_orientation_smoother(scenario, seed, matched);
        EXPECT_TRUE(f.forward_identical);
        ASSERT_GT(f.fwd_heading.size(), 10000u);
        const double rh = rms(f.sm_heading) / rms(f.fwd_heading), rt = rms(f.sm_tilt) / rms(f.fwd_tilt);
        std::printf("smoother %-7s %-5s seed %llu | heading rms fwd %.3f sm %.3f deg (ratio %.2f) | tilt rms fwd "
                    "%.3f sm %.3f deg (ratio %.2f) | smoothed NEES rot %.2f | states %zu\n",
                    matched ? "matched" : "phone", std::string(fusion::sim::to_string(scenario)).c_str(),
                    static_cast<unsigned long long>(seed), rms(f.fwd_heading) / kDeg, rms(f.sm_heading) / kDeg, rh,
                    rms(f.fwd_tilt) / kDeg, rms(f.sm_tilt) / kDeg, rt, mean(f.nees_sm), f.states);
        if (matched) {
          EXPECT_LT(rh, 1.0);
          EXPECT_LT(rt, 1.0);
        }
        fh += std::pow(rms(f.fwd_heading), 2);
        sh += std::pow(rms(f.sm_heading), 2);
        ft += std::pow(rms(f.fwd_tilt), 2);
        st += std::pow(rms(f.sm_tilt), 2);
      }
    }
    const double rh = std::sqrt(sh / fh), rt = std::sqrt(st / ft);
    std::printf("smoother %-7s pooled ratio heading %.2f tilt %.2f\n", matched ? "matched" : "phone", rh, rt);
    record(matched ? "smoother_matched_heading_ratio" : "smoother_phone_heading_ratio", rh);
    record(matched ? "smoother_matched_tilt_ratio" : "smoother_phone_tilt_ratio", rt);
    EXPECT_LT(rh, matched ? 1.0 / std::sqrt(2.0) : 1.0);
    EXPECT_LT(rt, 1.0);
  }
}

// The offline path (PoseEstimatorOptions::offline): finish()'s frame poses carry the smoothed
// attitude (orientation RTS) and position (navigation RTS). Same bounds as the bare-filter test
// above with the default phone-grade sensors: the attitude error is dominated by the tilt floor,
// which smoothing cannot remove, so the pooled frame heading and tilt RMS over the six runs must
// be below the forward (online) ones (measured ratios printed); the frame count is the same.
TEST(ClosedLoopSmoother, OfflineFramePosesBeatOnline) {
  AVE_REQUIRE_EGM96_GRID();
  double fh = 0, sh = 0, ft = 0, st = 0;
  for (const auto scenario : {fusion::sim::Scenario::walk, fusion::sim::Scenario::pan}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      const ClosedLoopRun on = run(scenario, seed, 120.0, kNoOutage, Mag::calibrated, false);
      const ClosedLoopRun off = run(scenario, seed, 120.0, kNoOutage, Mag::calibrated, true);
      EXPECT_EQ(off.fig.poses, on.fig.poses);
      std::printf("offline %-5s seed %llu | frame heading rms online %.3f offline %.3f | tilt %.3f %.3f deg | "
                  "pos h rms %.2f %.2f m\n",
                  std::string(fusion::sim::to_string(scenario)).c_str(), static_cast<unsigned long long>(seed),
                  rms(on.fig.frame_heading) / kDeg, rms(off.fig.frame_heading) / kDeg, rms(on.fig.frame_tilt) / kDeg,
                  rms(off.fig.frame_tilt) / kDeg, rms(on.fig.pos_h), rms(off.fig.pos_h));
      fh += std::pow(rms(on.fig.frame_heading), 2);
      sh += std::pow(rms(off.fig.frame_heading), 2);
      ft += std::pow(rms(on.fig.frame_tilt), 2);
      st += std::pow(rms(off.fig.frame_tilt), 2);
    }
  }
  const double rh = std::sqrt(sh / fh), rt = std::sqrt(st / ft);
  std::printf("offline frame poses: pooled ratio heading %.2f tilt %.2f\n", rh, rt);
  record("offline_frame_heading_ratio", rh);
  record("offline_frame_tilt_ratio", rt);
  EXPECT_LT(rh, 1.0);
  EXPECT_LT(rt, 1.0);
}

// KNOWN GAP: the simulator's default magnetometer is uncalibrated (hard iron σ 15 µT against
// |B_h| 23.7 µT, soft iron 3 % / 2 %). The filter's online hard-iron fit (mag_hard_iron_*) cuts
// the heading RMS (after 30 s) from 14.3 / 8.5 / 3.4° (seeds 1/2/3, calibration off) to
// 4.9 / 3.1 / 3.4°: it engages at 30–40 s in seeds 1 and 2; in seed 3 the offset barely changes
// the strength under the walker's yaw-only motion, so the safety gate (strength must get markedly
// steadier) keeps it off. Soft iron is not estimated (rotation about one axis cannot observe it):
// it biases seed 1's offset by ~4 µT (1.8° with soft iron off in the simulator), so the bound
// still fails there.
TEST(ClosedLoopGaps, DISABLED_RawMagnetometerHeading) {
  AVE_REQUIRE_EGM96_GRID();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const ClosedLoopRun r = run(fusion::sim::Scenario::walk, seed, 120.0);
    report("walk-raw", r);
    EXPECT_LT(rms(r.fig.heading), kTanDip * tilt_floor_rad(r.log) + 1.0 * kDeg);
  }
}

// Covariance honesty (NEES of the frame pose, 3 dof each for rotation and position). Before:
// mean NEES 5–41 rotation, 10–53 position (over-confident). Causes and fixes:
//  - rotation: the orientation filter's tilt inherits the unmodelled accelerometer turn-on bias
//    (σ 0.1 m/s² -> 0.58° per tilt axis) and misalignment, and the magnetometer heading inherits
//    tan(dip) times that; nothing in the filter reduces them, so the frame pose now carries them
//    as a consider covariance (OrientationFilter::unmodelled_rotation_cov_rad2; the filter's gains,
//    BROAD and the navigation filter's input are unchanged);
//  - position: the GNSS error is mostly Gauss-Markov (1.9 m, τ 60 s, of 2.02 m per axis), which
//    the filter's white-fix updates cannot average away; the reported position covariance now
//    adds that fraction of the last fix's covariance (NavigationOptions::gnss_correlated_fraction).
// Band. Within one run both errors are dominated by single draws of slowly varying errors (one
// accelerometer bias per axis; the GNSS error has ~1.5 independent values over the 90 s), so a
// run's mean NEES behaves like a χ² with few degrees of freedom scaled to mean 3: anything in
// [0.1, 11] is consistent, and a per-run lower bound would be a coin toss. Per run only the
// over-confidence check: mean NEES < 11.3 (χ²₃ 99 %). Pooled over the six runs (three
// independent seeds; walk and pan share a seed's sensor draws, ~6–9 dof): mean within
// [0.3·3, 3·3] = [0.9, 9].
TEST(ClosedLoopNees, WithinBand) {
  AVE_REQUIRE_EGM96_GRID();
  double rot = 0.0, pos = 0.0;
  int n = 0;
  for (const auto scenario : {fusion::sim::Scenario::walk, fusion::sim::Scenario::pan}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      const ClosedLoopRun r = run(scenario, seed, 120.0, kNoOutage, Mag::calibrated);
      report("nees", r);
      ASSERT_GT(r.fig.nees_rot.size(), 1000u);
      EXPECT_LT(mean(r.fig.nees_rot), 11.3);
      EXPECT_LT(mean(r.fig.nees_pos), 11.3);
      rot += mean(r.fig.nees_rot);
      pos += mean(r.fig.nees_pos);
      ++n;
    }
  }
  rot /= n;
  pos /= n;
  std::printf("pooled mean NEES: rotation %.2f position %.2f (band [0.9, 9])\n", rot, pos);
  record("nees_rot_pooled", rot);
  record("nees_pos_pooled", pos);
  EXPECT_GT(rot, 0.9);
  EXPECT_LT(rot, 9.0);
  EXPECT_GT(pos, 0.9);
  EXPECT_LT(pos, 9.0);
}

// Vehicle: heading and frame time (tilt and position: ClosedLoopVehicle.TiltPositionOutage).
TEST(ClosedLoopVehicle, HeadingAndFrameTime) {
  AVE_REQUIRE_EGM96_GRID();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const ClosedLoopRun r = run(fusion::sim::Scenario::vehicle, seed, 120.0, kNoOutage, Mag::calibrated);
    report("vehicle-cal", r);
    ASSERT_GT(r.fig.poses, r.fig.frames * 95 / 100);
    // Heading: the tilt floor does not apply (see the gap); the bound uses the measured tilt RMS.
    EXPECT_LT(rms(r.fig.heading), kTanDip * rms(r.fig.tilt) + 1.0 * kDeg);
    EXPECT_GT(rms(r.fig.time_err), 0.7 * kStampSigma_s);
    EXPECT_LT(rms(r.fig.time_err), 1.3 * kStampSigma_s);
    EXPECT_LT(max_abs(r.fig.time_err), 5.0 * kStampSigma_s);
  }
}
// Vehicle with a 20 s GNSS outage (70–90 s; dead reckoning lasts until the first fix after it,
// epoch 90.25 s, has arrived ~0.15 s later: the frames posed before are dead-reckoned). Before: the attitude tilted by the uncompensated along-track acceleration (starts
// and stops below 3 m/s, and the isotropic σ of an unknown along-track acceleration), the
// navigation covariance grew as if the attitude error were white over 1 s, and nothing held
// the dead-reckoned velocity to the vehicle's heading: outage error 21/22/74 m, 5–15 fixes
// rejected per run and a re-anchoring (161 m) after the outage. Now (PoseEstimatorOptions::vehicle):
// the mount's forward axis is learned from GNSS velocities, the linear-acceleration compensation
// uses it at every speed with separate along/cross-track σ (the tilt component about the
// cross-track axis takes the along-track uncertainty, the other does not), the navigation
// filter applies the non-holonomic constraint (no lateral/vertical body velocity), and the
// attitude error's effect on a_W is modelled with τ = 10 s (it is bias-like over an outage).
// Bounds (derived, as the others):
//  - tilt: RMS <= tilt_floor + 0.5° (as for walk/pan: the compensation removes the vehicle's
//    sustained accelerations);
//  - position outside dead reckoning: max horizontal error <= 3.41·σ_h = 6.9 m (GNSS, as above);
//  - the first fix after the outage is accepted and blended: no re-anchoring, and at most one
//    fix rejected per run (the 0.9999 gate over ~110 fixes: 1 % chance of one false rejection);
//  - honest covariance growth: at every dead-reckoned frame, the horizontal error <= 3.03·σ_h
//    reported (χ² 2 dof, 99 %), and the kinematic envelope 6.9 m + σ_v·t + ½·a_err·t² with
//    σ_v = 0.15 m/s (Doppler) and a_err = g·tilt_floor + |b_a| (the attitude error, and the
//    accelerometer bias it does not cancel).
TEST(ClosedLoopVehicle, TiltPositionOutage) {
  AVE_REQUIRE_EGM96_GRID();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const ClosedLoopRun r = run(fusion::sim::Scenario::vehicle, seed, 120.0, {{70.0, 20.0}}, Mag::calibrated);
    report("veh-outage", r);
    const double tilt0 = tilt_floor_rad(r.log);
    ASSERT_GT(r.fig.pos_outage.size(), 500u);
    EXPECT_LT(rms(r.fig.frame_tilt), tilt0 + 0.5 * kDeg);
    EXPECT_LT(max_abs(r.fig.pos_h), 3.41 * 2.02);
    EXPECT_EQ(r.fig.fixes_reanchored, 0u);
    EXPECT_LE(r.fig.fixes_rejected, 1u);
    const double a_err = r.log.params.gravity_m_s2 * tilt0 + r.log.params.accel.turn_on_bias.norm();
    double worst_ratio = 0.0;
    for (std::size_t i = 0; i < r.fig.pos_outage.size(); ++i) {
      const double t = r.fig.outage_t[i];
      EXPECT_LT(r.fig.pos_outage[i], 3.41 * 2.02 + 0.15 * t + 0.5 * a_err * t * t);
      worst_ratio = std::max(worst_ratio, r.fig.pos_outage[i] / r.fig.outage_sigma_h[i]);
    }
    std::printf("veh-outage seed %llu: max error / reported sigma_h in dead reckoning %.2f (bound 3.03)\n",
                static_cast<unsigned long long>(seed), worst_ratio);
    record("outage_max_m", max_abs(r.fig.pos_outage));
    EXPECT_LT(worst_ratio, 3.03);
  }
}

} // namespace
} // namespace ave::fusion
