// Closed loop: the simulator's phone-grade samples (default SimOptions sensor models), delivered
// in host arrival order as a daemon receives them, into PoseEstimator (and, for the heading, into
// a bare OrientationFilter); the frame poses are compared to the truth at each frame's true
// mid-exposure time.
#include "ave/fusion/orientation_filter.hpp"
#include "ave/fusion/pose_estimator.hpp"
#include "ave/fusion/sim/simulator.hpp"
#include "ave/geo/geoid.hpp"
#include "ave/geo/magnetic_model.hpp"
#include "ave/geo/world_frame.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>
#include <variant>
#include <vector>

namespace ave::fusion {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

#define AVE_REQUIRE_EGM96_GRID()                                                  \
  if (!std::filesystem::exists(::ave::geo::default_egm96_grid_path()))            \
  GTEST_SKIP() << ::ave::geo::default_egm96_grid_path() << " is absent (Debian package proj-data)"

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
  std::variant<GyroSample, AccelSample, MagSample, GnssFix, FrameTiming> sample;
};

std::vector<Arrival> arrivals(const sim::SimLog& log) {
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

MagneticReference wmm_reference(const sim::SimLog& log) {
  const auto& o = log.options;
  const auto f = geo::MagneticModel::wmm2025().field(o.anchor.lat_deg, o.anchor.lon_deg,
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
  std::vector<double> time_err;                   // s: estimator mid-exposure - truth
  std::vector<double> nees_rot, nees_pos;
  std::size_t frames = 0, poses = 0;
  std::uint64_t mag_rejected = 0;
  std::uint64_t fixes_rejected = 0;
};

struct Run {
  sim::SimLog log;
  Figures fig;
};

constexpr double kConvergence_s = 30.0;

Run run(sim::Scenario scenario, std::uint64_t seed, double duration_s, const std::vector<sim::TimeWindow>& outages = {}) {
  sim::SimOptions o;
  o.scenario = scenario;
  o.seed = seed;
  o.duration_s = duration_s;
  o.gnss.outages = outages;
  Run r{sim::simulate(o), {}};
  const sim::SimLog& log = r.log;
  Figures& fig = r.fig;
  const MagneticReference ref = wmm_reference(log);
  const double gamma = log.params.grid_convergence_rad;
  const Eigen::Quaterniond q_grid_true(Eigen::AngleAxisd(gamma, Eigen::Vector3d::UnitZ()));

  PoseEstimatorOptions po;
  po.imu_device = "phone";
  auto geoid = std::make_shared<const geo::Egm96Geoid>(o.geoid_grid);
  PoseEstimator est(po, geo::WorldFrame(o.anchor), geoid);
  est.set_magnetic_reference(ref);
  OrientationFilter orient(po.orientation);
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
    const sim::TruthSample tr = log.truth_at_device(e->device_ns);
    const double t = to_s(tr.true_ns);
    if (t < kConvergence_s) return;
    const Eigen::Vector3d d = world_error(tr.q_W_B, (q_grid_true * e->q_W_B).normalized());
    fig.heading.push_back(d.z());
    fig.tilt.push_back(std::hypot(d.x(), d.y()));
    if (in_disturbance(t)) fig.heading_disturbed.push_back(d.z());
  };

  std::vector<FramePose> poses;
  for (const Arrival& a : arrivals(log)) {
    std::visit(
        [&](const auto& s) {
          using T = std::decay_t<decltype(s)>;
          if constexpr (std::is_same_v<T, GyroSample>) {
            est.add_gyro("phone", s);
            orient.add_gyro(s);
            check_orientation();
          } else if constexpr (std::is_same_v<T, AccelSample>) {
            est.add_accel("phone", s);
            orient.add_accel(s);
          } else if constexpr (std::is_same_v<T, MagSample>) {
            est.add_mag("phone", s);
            orient.add_mag(s);
          } else if constexpr (std::is_same_v<T, GnssFix>) {
            est.add_gnss("phone", s);
          } else {
            est.add_frame("phone", s);
          }
        },
        a.sample);
    for (FramePose& p : est.take_poses()) poses.push_back(std::move(p));
  }
  for (FramePose& p : est.finish()) poses.push_back(std::move(p));
  fig.frames = log.frames.size();
  fig.poses = poses.size();
  fig.mag_rejected = orient.warnings().mag_rejected;
  fig.fixes_rejected = est.navigation().warnings().fixes_rejected;

  const Eigen::Matrix3d R_B_C = po.extrinsics.R_B_C;
  for (const FramePose& p : poses) {
    const std::size_t i = p.frame_id;  // frame ids count from 0 and index log.frames
    const sim::TruthSample tr = log.frame_truth(i);
    fig.time_err.push_back(to_s(p.device_ns - tr.device_ns));
    const double t = to_s(tr.true_ns);
    const Eigen::Matrix3d R_true = tr.q_W_B.toRotationMatrix() * R_B_C;
    const Eigen::Vector3d dp = tr.p_W_m + tr.q_W_B * po.extrinsics.t_B_C_m - p.T_W_C.translation();
    bool outage = false;
    for (const auto& w : outages)
      if (w.contains(t)) {
        outage = true;
        fig.pos_outage.push_back(dp.norm());
        fig.outage_t.push_back(t - w.start_s);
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

void report(const char* name, const Run& r) {
  const Figures& f = r.fig;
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

TEST(ClosedLoop, Measure) {
  AVE_REQUIRE_EGM96_GRID();
  for (auto sc : {sim::Scenario::walk, sim::Scenario::pan, sim::Scenario::vehicle})
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      const Run r = run(sc, seed, 120.0, sc == sim::Scenario::vehicle ? std::vector<sim::TimeWindow>{{70.0, 20.0}}
                                                                       : std::vector<sim::TimeWindow>{});
      report(std::string(sim::to_string(sc)).c_str(), r);
    }
}

} // namespace
} // namespace ave::fusion
