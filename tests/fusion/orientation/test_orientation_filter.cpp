// OrientationFilter on synthetic motion with known truth, plus the input-robustness, reorder,
// history and determinism contracts.
#include "ave/base/core/error.hpp"
#include "fusion/orientation/orientation_filter.hpp"
#include "ave/base/geo/magnetic_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <thread>
#include <vector>

namespace {

using ave::fusion::orientation::OrientationFilter;
using ave::fusion::orientation::OrientationFilterOptions;
using Eigen::Quaterniond;
using Eigen::Vector3d;

constexpr double kDeg = std::numbers::pi / 180.0;

struct ImuSample {
  std::int64_t t_ns;
  Vector3d gyro, accel, mag;
  Quaterniond truth;
};

// A device resting for `rest_s`, then turning smoothly about all axes, sampled at `rate_hz`;
// gyro bias `bias`, white noise from a fixed seed (deterministic), field `b_W_uT`.
std::vector<ImuSample> simulate(double duration_s, double rest_s, double rate_hz, const Vector3d& bias,
                                const Vector3d& b_W_uT, double yaw0_rad, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<ImuSample> out;
  const double dt = 1.0 / rate_hz;
  Quaterniond q(Eigen::AngleAxisd(yaw0_rad, Vector3d::UnitZ()) * Eigen::AngleAxisd(0.1, Vector3d::UnitX()));
  const int n = static_cast<int>(duration_s * rate_hz);
  for (int i = 0; i < n; ++i) {
    const double t = i * dt;
    Vector3d w = Vector3d::Zero();
    if (t > rest_s) {
      const double u = t - rest_s;
      w = Vector3d(0.6 * std::sin(0.7 * u), 0.5 * std::sin(0.45 * u + 1.0), 0.8 * std::sin(0.3 * u));
    }
    // Integrate the truth with the rate of the interval ending at t (the filter's convention).
    if (i > 0) {
      const Vector3d a = w * dt;
      if (a.norm() > 0) q = q * Quaterniond(Eigen::AngleAxisd(a.norm(), a.normalized()));
      q.normalize();
    }
    ImuSample s;
    s.t_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    s.truth = q;
    s.gyro = w + bias + 0.002 * Vector3d(noise(rng), noise(rng), noise(rng));
    s.accel = q.conjugate() * Vector3d(0, 0, 9.80665) + 0.02 * Vector3d(noise(rng), noise(rng), noise(rng));
    s.mag = q.conjugate() * b_W_uT + 0.2 * Vector3d(noise(rng), noise(rng), noise(rng));
    out.push_back(s);
  }
  return out;
}

double angle_between(const Quaterniond& a, const Quaterniond& b) {
  return 2.0 * std::acos(std::min(1.0, std::abs((a * b.conjugate()).w())));
}

double heading_error(const Quaterniond& est, const Quaterniond& truth) {
  const Quaterniond e = est * truth.conjugate();
  return 2.0 * std::atan(std::abs(e.z() / e.w()));
}

Vector3d berlin_field_enu_uT(ave::fusion::orientation::MagneticReference* ref) {
  const auto f = ave::base::geo::MagneticModel::wmm2025().field(52.52, 13.40, 80.0, 2026.3);
  ref->total_uT = f.total_uT;
  ref->inclination_rad = f.inclination_rad;
  ref->declination_rad = f.declination_rad;
  return f.b_enu_uT;
}

std::uint64_t hash_estimate(std::uint64_t h, const ave::fusion::orientation::OrientationEstimate& e) {
  const double v[7] = {e.q_W_B.w(), e.q_W_B.x(), e.q_W_B.y(), e.q_W_B.z(),
                       e.gyro_bias_rad_s.x(), e.gyro_bias_rad_s.y(), e.gyro_bias_rad_s.z()};
  for (double d : v) {
    std::uint64_t bits;
    std::memcpy(&bits, &d, 8);
    h = (h ^ bits) * 1099511628211ull;
  }
  return h;
}

std::uint64_t run_hash(const std::vector<ImuSample>& data, const ave::fusion::orientation::MagneticReference& ref) {
  OrientationFilter f;
  f.set_magnetic_reference(ref);
  std::uint64_t h = 1469598103934665603ull;
  for (const auto& s : data) {
    f.update(s.t_ns, s.gyro, s.accel, &s.mag);
    h = hash_estimate(h, *f.current());
  }
  return h;
}

TEST(OrientationFilter, TracksSyntheticMotionAndTrueNorth) {
  ave::fusion::orientation::MagneticReference ref;
  const Vector3d b_W = berlin_field_enu_uT(&ref);
  ASSERT_GT(ref.declination_rad, 2.0 * kDeg);  // the test is only meaningful with a declination
  const auto data = simulate(120.0, 10.0, 200.0, Vector3d(0.01, -0.006, 0.004), b_W, 0.8);
  OrientationFilter f;
  f.set_magnetic_reference(ref);
  double max_err_after_settle = 0.0, max_heading = 0.0;
  for (const auto& s : data) {
    f.update(s.t_ns, s.gyro, s.accel, &s.mag);
    ASSERT_TRUE(f.current()->q_W_B.coeffs().allFinite());
    if (s.t_ns > 20'000'000'000) {
      max_err_after_settle = std::max(max_err_after_settle, angle_between(f.current()->q_W_B, s.truth));
      max_heading = std::max(max_heading, heading_error(f.current()->q_W_B, s.truth));
    }
  }
  EXPECT_LT(max_err_after_settle, 2.0 * kDeg);
  // Heading is to TRUE north: an error of the declination would show here.
  EXPECT_LT(max_heading, 0.5 * ref.declination_rad);
  EXPECT_NEAR(f.current()->gyro_bias_rad_s.x(), 0.01, 0.002);
  EXPECT_NEAR(f.current()->gyro_bias_rad_s.y(), -0.006, 0.002);
  EXPECT_NEAR(f.current()->gyro_bias_rad_s.z(), 0.004, 0.002);
  EXPECT_EQ(f.warnings().non_finite_samples + f.warnings().late_samples + f.warnings().covariance_repairs, 0u);
}

TEST(OrientationFilter, RestDetectionEstimatesBias) {
  ave::fusion::orientation::MagneticReference ref;
  const Vector3d b_W = berlin_field_enu_uT(&ref);
  const auto data = simulate(20.0, 100.0, 200.0, Vector3d(0.02, 0.01, -0.015), b_W, 0.0);
  OrientationFilterOptions o;
  o.mode = ave::fusion::orientation::OrientationMode::imu_6d;  // the z bias must come from rest detection alone
  OrientationFilter f(o);
  for (const auto& s : data) f.update(s.t_ns, s.gyro, s.accel, nullptr);
  EXPECT_TRUE(f.current()->at_rest);
  EXPECT_NEAR(f.current()->gyro_bias_rad_s.z(), -0.015, 0.001);
  EXPECT_NEAR(f.current()->gyro_bias_rad_s.x(), 0.02, 0.001);
}

TEST(OrientationFilter, SixDModeIgnoresMagnetometer) {
  ave::fusion::orientation::MagneticReference ref;
  const Vector3d b_W = berlin_field_enu_uT(&ref);
  const auto data = simulate(10.0, 2.0, 100.0, Vector3d::Zero(), b_W, 1.0);
  OrientationFilterOptions o;
  o.mode = ave::fusion::orientation::OrientationMode::imu_6d;
  OrientationFilter a(o), b(o);
  for (const auto& s : data) {
    a.update(s.t_ns, s.gyro, s.accel, &s.mag);
    b.update(s.t_ns, s.gyro, s.accel, nullptr);
  }
  EXPECT_EQ(a.current()->q_W_B.coeffs(), b.current()->q_W_B.coeffs());
}

TEST(OrientationFilter, OptionsRoundTrip) {
  OrientationFilterOptions o;
  o.mode = ave::fusion::orientation::OrientationMode::imu_6d;
  o.accel_lowpass_s = 1.25;
  o.mag_learn_reference = false;
  o.history_capacity = 17;
  const auto back = OrientationFilterOptions::parse(o.to_string() + "# comment\n\n");
  EXPECT_EQ(back.to_string(), o.to_string());
  EXPECT_THROW(OrientationFilterOptions::parse("no_such_key=1"), ave::base::core::InputError);
  EXPECT_THROW(OrientationFilterOptions::parse("accel_lowpass_s=abc"), ave::base::core::InputError);
  EXPECT_THROW(OrientationFilterOptions::parse("accel_tilt_noise_rad_sqrt_s=-1"), ave::base::core::InputError);
  EXPECT_THROW(OrientationFilterOptions::parse("mode=10d"), ave::base::core::InputError);
}

TEST(OrientationFilter, BadInputIsCountedNeverNaN) {
  ave::fusion::orientation::MagneticReference ref;
  const Vector3d b_W = berlin_field_enu_uT(&ref);
  const auto data = simulate(30.0, 3.0, 100.0, Vector3d::Zero(), b_W, 0.3);
  OrientationFilter f;
  f.set_magnetic_reference(ref);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::int64_t gap_ns = 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const auto& s = data[i];
    const std::int64_t t = s.t_ns + gap_ns;
    if (i == 500) f.update(t, Vector3d(nan, 0, 0), s.accel, &s.mag);              // NaN gyro
    else if (i == 501) f.update(t, s.gyro, Vector3d(0, inf, 0), &s.mag);         // inf accel
    else if (i == 502) { const Vector3d m(nan, nan, nan); f.update(t, s.gyro, s.accel, &m); }
    else if (i >= 800 && i < 840) f.update(t, data[800].gyro, data[800].accel, &data[800].mag);  // stuck
    else f.update(t, s.gyro, s.accel, &s.mag);
    if (i == 1000) f.update(t - 50'000'000, s.gyro, s.accel, &s.mag);            // time goes backwards
    if (i == 1200) gap_ns += 2'000'000'000;                                       // 2 s gap, then a burst
    const auto e = f.current();
    ASSERT_TRUE(e->q_W_B.coeffs().allFinite()) << i;
    ASSERT_TRUE(e->rotation_cov_rad2.allFinite()) << i;
    ASSERT_TRUE(e->gyro_bias_rad_s.allFinite()) << i;
  }
  const auto& w = f.warnings();
  EXPECT_EQ(w.non_finite_samples, 3u);
  EXPECT_EQ(w.late_samples, 1u);
  EXPECT_GE(w.stuck_sensor_runs, 2u);       // gyro and accel (mag repeats are held values)
  EXPECT_GE(w.stuck_samples_dropped, 16u);
  EXPECT_EQ(w.gaps, 1u);
  // After the gap and the stuck run the filter recovers.
  EXPECT_LT(angle_between(f.current()->q_W_B, data.back().truth), 3.0 * kDeg);
}

TEST(OrientationFilter, ReorderBufferGivesTheOrderedResult) {
  ave::fusion::orientation::MagneticReference ref;
  const Vector3d b_W = berlin_field_enu_uT(&ref);
  const auto data = simulate(20.0, 3.0, 100.0, Vector3d(0.003, 0, 0), b_W, 0.3);
  OrientationFilter ordered, shuffled;
  ordered.set_magnetic_reference(ref);
  shuffled.set_magnetic_reference(ref);
  auto feed = [](OrientationFilter& f, const ImuSample& s, int which) {
    const ave::base::core::SampleTime t{s.t_ns, 0};
    if (which == 0) f.add_gyro({t, s.gyro});
    if (which == 1) f.add_accel({t, s.accel});
    if (which == 2) f.add_mag({t, s.mag});
  };
  for (const auto& s : data)
    for (int k = 0; k < 3; ++k) feed(ordered, s, k);
  // Deliver in blocks of 2 samples (10 ms, inside the 20 ms window), each block's streams in
  // reverse time order.
  for (std::size_t i = 0; i < data.size(); i += 2) {
    for (int k = 2; k >= 0; --k)
      for (std::size_t j = std::min(data.size(), i + 2); j-- > i;) feed(shuffled, data[j], k);
  }
  ordered.flush();
  shuffled.flush();
  EXPECT_EQ(ordered.current()->q_W_B.coeffs(), shuffled.current()->q_W_B.coeffs());
  EXPECT_EQ(shuffled.warnings().late_samples, 0u);
  // A sample older than the window is dropped and counted; a duplicate likewise.
  shuffled.add_gyro({{data[10].t_ns, 0}, data[10].gyro});
  EXPECT_EQ(shuffled.warnings().late_samples, 1u);
}

TEST(OrientationFilter, EstimateAtInterpolatesHistory) {
  ave::fusion::orientation::MagneticReference ref;
  const Vector3d b_W = berlin_field_enu_uT(&ref);
  const auto data = simulate(12.0, 2.0, 100.0, Vector3d::Zero(), b_W, 0.3);
  OrientationFilter f;
  f.set_magnetic_reference(ref);
  std::vector<ave::fusion::orientation::OrientationEstimate> states;
  for (const auto& s : data) {
    f.update(s.t_ns, s.gyro, s.accel, &s.mag);
    states.push_back(*f.current());
  }
  const auto& a = states[states.size() - 10];
  const auto& b = states[states.size() - 9];
  const auto exact = f.estimate_at(a.device_ns);
  ASSERT_TRUE(exact);
  EXPECT_EQ(exact->q_W_B.coeffs(), a.q_W_B.coeffs());
  const auto mid = f.estimate_at((a.device_ns + b.device_ns) / 2);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(angle_between(mid->q_W_B, a.q_W_B), angle_between(mid->q_W_B, b.q_W_B), 1e-9);
  EXPECT_FALSE(f.estimate_at(data.back().t_ns + 1));
  EXPECT_FALSE(f.estimate_at(data.front().t_ns - 1));  // older than the 2048 stored states
}

TEST(OrientationFilter, DeterministicAcrossRunsAndThreads) {
  ave::fusion::orientation::MagneticReference ref;
  const Vector3d b_W = berlin_field_enu_uT(&ref);
  const auto data = simulate(20.0, 3.0, 200.0, Vector3d(0.004, -0.002, 0.001), b_W, 2.0);
  const std::uint64_t first = run_hash(data, ref);
  EXPECT_EQ(first, run_hash(data, ref));
  std::vector<std::uint64_t> hashes(4, 0);
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < hashes.size(); ++i)
    threads.emplace_back([&, i] { hashes[i] = run_hash(data, ref); });
  for (auto& t : threads) t.join();
  for (std::uint64_t h : hashes) EXPECT_EQ(h, first);
}

} // namespace
