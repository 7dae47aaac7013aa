// Each sensor model's statistics: Allan deviation of white noise and bias random walk, the
// Gauss-Markov bias, turn-on errors, quantisation and saturation; the magnetometer's affine
// model; GNSS noise and correlation; camera timing; clocks and delivery.
#include "fusion/sim/sensors.hpp"
#include "ave/base/geo/geoid.hpp"
#include "ave/base/geo/world_frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <vector>

namespace ave::fusion::sim {
namespace {

// Overlapping Allan deviation of a rate signal y sampled at fs_hz, at averaging time m / fs_hz.
double allan_deviation(const std::vector<double>& y, double fs_hz, std::size_t m) {
  std::vector<double> theta(y.size() + 1, 0.0);
  for (std::size_t i = 0; i < y.size(); ++i) theta[i + 1] = theta[i] + y[i] / fs_hz;
  const double tau = static_cast<double>(m) / fs_hz;
  const std::size_t n = theta.size();
  double sum = 0;
  for (std::size_t k = 0; k + 2 * m < n; ++k) {
    const double d = theta[k + 2 * m] - 2 * theta[k + m] + theta[k];
    sum += d * d;
  }
  return std::sqrt(sum / (2.0 * tau * tau * static_cast<double>(n - 2 * m)));
}

GyroOptions quiet_gyro() {
  GyroOptions o;
  o.noise_density_rad_s_sqrt_hz = 0;
  o.bias_random_walk_rad_s2_sqrt_hz = 0;
  o.bias_instability_rad_s = 0;
  o.turn_on_bias_sigma_rad_s = 0;
  o.scale_factor_sigma = 0;
  o.misalignment_sigma_rad = 0;
  o.quantization_rad_s = 0;
  o.saturation_rad_s = 0;
  return o;
}

// The three axes' static output of a gyro over duration_s.
std::vector<std::vector<double>> static_gyro_run(const GyroOptions& o, double duration_s, std::uint64_t seed) {
  GyroSim gyro(o, Rng(seed));
  std::vector<std::vector<double>> axes(3);
  const auto n = static_cast<std::size_t>(duration_s * o.rate_hz);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d y = gyro.measure(Eigen::Vector3d::Zero(), i == 0 ? 0.0 : 1.0 / o.rate_hz);
    for (int a = 0; a < 3; ++a) axes[static_cast<std::size_t>(a)].push_back(y[a]);
  }
  return axes;
}

TEST(GyroSim, AllanDeviationOfWhiteNoiseRecoversTheNoiseDensity) {
  GyroOptions o = quiet_gyro();
  o.noise_density_rad_s_sqrt_hz = 1.2217e-4;
  const auto axes = static_gyro_run(o, 600.0, 1);
  for (const auto& y : axes) {
    // White noise: σ(τ) = N / √τ, a -1/2 slope; read N at τ = 1 s.
    const double a01 = allan_deviation(y, o.rate_hz, 20), a1 = allan_deviation(y, o.rate_hz, 200),
                 a10 = allan_deviation(y, o.rate_hz, 2000);
    EXPECT_NEAR(a1 * std::sqrt(1.0), o.noise_density_rad_s_sqrt_hz, 0.1 * o.noise_density_rad_s_sqrt_hz);
    const double slope = std::log10(a10 / a01) / 2.0;
    EXPECT_NEAR(slope, -0.5, 0.05);
  }
}

TEST(GyroSim, BiasRandomWalkGrowsAsItsDensityAndHasAPlusHalfAllanSlope) {
  GyroOptions o = quiet_gyro();
  o.rate_hz = 50.0;
  o.bias_random_walk_rad_s2_sqrt_hz = 2.0e-5;
  GyroSim gyro(o, Rng(2));
  // Increments of the true bias over 1 s: variance K² · 1 s, three axes × 3000 increments.
  std::vector<std::vector<double>> axes(3);
  double sum2 = 0;
  int n = 0;
  Eigen::Vector3d last = gyro.bias_rad_s();
  for (int i = 1; i <= 3000 * 50; ++i) {
    const Eigen::Vector3d y = gyro.measure(Eigen::Vector3d::Zero(), 1.0 / o.rate_hz);
    for (int a = 0; a < 3; ++a) axes[static_cast<std::size_t>(a)].push_back(y[a]);
    if (i % 50 == 0) {
      const Eigen::Vector3d b = gyro.bias_rad_s();
      sum2 += (b - last).squaredNorm();
      n += 3;
      last = b;
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), o.bias_random_walk_rad_s2_sqrt_hz, 0.05 * o.bias_random_walk_rad_s2_sqrt_hz);
  for (const auto& y : axes) {
    // Rate random walk: σ(τ) = K √(τ/3).
    const double a10 = allan_deviation(y, o.rate_hz, 500), a100 = allan_deviation(y, o.rate_hz, 5000);
    EXPECT_NEAR(std::log10(a100 / a10), 0.5, 0.2);
    EXPECT_NEAR(a10 / (o.bias_random_walk_rad_s2_sqrt_hz * std::sqrt(10.0 / 3.0)), 1.0, 0.35);
  }
}

TEST(AccelSim, AllanDeviationOfWhiteNoiseRecoversTheNoiseDensity) {
  AccelOptions o;
  o.bias_random_walk_m_s3_sqrt_hz = 0;
  o.bias_instability_m_s2 = 0;
  o.quantization_m_s2 = 0;
  AccelSim accel(o, Rng(3));
  std::vector<double> y;
  for (int i = 0; i < 600 * 200; ++i) y.push_back(accel.measure(Eigen::Vector3d(0, 0, 9.8), i ? 0.005 : 0.0).z());
  EXPECT_NEAR(allan_deviation(y, 200.0, 200), o.noise_density_m_s2_sqrt_hz, 0.1 * o.noise_density_m_s2_sqrt_hz);
}

TEST(InertialErrorModel, GaussMarkovBiasHasItsSigmaAndCorrelationTime) {
  const InertialErrorModel::Parameters p{10.0, 0.0, 0.0, 0.01, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  InertialErrorModel model(p, Rng(4));
  std::vector<double> b;
  for (int i = 0; i < 200000; ++i) b.push_back(model.measure(Eigen::Vector3d::Zero(), 0.1).x());
  double s2 = 0, c = 0;
  const std::size_t lag = 20;  // 2 s = τ
  for (std::size_t i = 0; i < b.size(); ++i) {
    s2 += b[i] * b[i];
    if (i + lag < b.size()) c += b[i] * b[i + lag];
  }
  const double var = s2 / static_cast<double>(b.size());
  EXPECT_NEAR(std::sqrt(var), 0.01, 0.001);
  EXPECT_NEAR(c / static_cast<double>(b.size() - lag) / var, std::exp(-1.0), 0.05);
}

TEST(InertialErrorModel, TurnOnErrorsFollowTheAffineModelAndTheirSigmas) {
  GyroOptions o = quiet_gyro();
  o.turn_on_bias_sigma_rad_s = 0.01;
  o.scale_factor_sigma = 0.003;
  o.misalignment_sigma_rad = 0.002;
  double bias2 = 0, scale2 = 0, mis2 = 0;
  constexpr int runs = 400;
  for (int seed = 0; seed < runs; ++seed) {
    GyroSim g(o, Rng(static_cast<std::uint64_t>(seed)));
    const InertialErrors& e = g.errors();
    const Eigen::Vector3d w(0.3, -1.2, 2.0);
    // Noise-free: exactly M w + b.
    ASSERT_LT((g.measure(w, 0.0) - (e.transform * w + e.turn_on_bias)).norm(), 1e-15);
    bias2 += e.turn_on_bias.squaredNorm();
    // To first order M ≈ I + diag(s) + A: the diagonal carries the scale, the rest the misalignment.
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        const double m = e.transform(r, c) - (r == c ? 1.0 : 0.0);
        (r == c ? scale2 : mis2) += m * m;
      }
    EXPECT_NE(e.transform(0, 1), e.transform(1, 0));  // non-orthogonal, not a rotation
  }
  EXPECT_NEAR(std::sqrt(bias2 / (3 * runs)), 0.01, 0.001);
  EXPECT_NEAR(std::sqrt(scale2 / (3 * runs)), 0.003, 0.0003);
  EXPECT_NEAR(std::sqrt(mis2 / (6 * runs)), 0.002, 0.0002);
}

TEST(InertialErrorModel, QuantisesAndSaturates) {
  GyroOptions o = quiet_gyro();
  o.quantization_rad_s = 1e-3;
  o.saturation_rad_s = 2.0;
  GyroSim g(o, Rng(1));
  const Eigen::Vector3d y = g.measure(Eigen::Vector3d(0.01234, -5.0, 1.9996), 0.0);
  EXPECT_DOUBLE_EQ(y.x(), 0.012);
  EXPECT_DOUBLE_EQ(y.y(), -2.0);
  EXPECT_DOUBLE_EQ(y.z(), 2.0);
  GyroOptions bad = quiet_gyro();
  bad.noise_density_rad_s_sqrt_hz = -1;
  EXPECT_THROW(GyroSim(bad, Rng(1)), std::invalid_argument);
}

TEST(MagSim, HardAndSoftIronAreExactlyAffine) {
  MagOptions o;
  o.noise_sigma_uT = 0;
  o.quantization_uT = 0;
  o.saturation_uT = 0;
  const Eigen::Vector3d B(0.8, 23.5, -39.8);
  MagSim mag(o, Rng(5), B, {});
  const MagErrors& e = mag.errors();
  EXPECT_GT(e.hard_iron_uT.norm(), 1.0);
  EXPECT_TRUE(e.soft_iron.isApprox(e.soft_iron.transpose()));
  EXPECT_FALSE(e.soft_iron.isApprox(Eigen::Matrix3d::Identity(), 1e-3));
  Rng rng(6);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalized();
    const Eigen::Vector3d expected = e.soft_iron * (q.conjugate() * B) + e.hard_iron_uT;
    EXPECT_LT((mag.measure(1.0, q) - expected).norm(), 1e-12);
  }
}

TEST(MagSim, DisturbancesRampInAndOutOfTheirWindow) {
  MagDisturbance d{.start_s = 10.0, .duration_s = 4.0, .ramp_s = 1.0, .field_W_uT = Eigen::Vector3d(30, 0, 0)};
  EXPECT_EQ(d.envelope(9.9), 0.0);
  EXPECT_NEAR(d.envelope(10.5), 0.5, 1e-12);
  EXPECT_EQ(d.envelope(12.0), 1.0);
  EXPECT_NEAR(d.envelope(13.5), 0.5, 1e-12);
  EXPECT_EQ(d.envelope(14.0), 0.0);
  MagOptions o;
  MagSim mag(o, Rng(1), Eigen::Vector3d(0, 20, -40), {d});
  EXPECT_EQ(mag.field_W_uT(12.0), Eigen::Vector3d(30, 20, -40));
  EXPECT_EQ(mag.field_W_uT(20.0), Eigen::Vector3d(0, 20, -40));
  // Noise per sample: σ as configured.
  double s2 = 0;
  MagOptions noisy;
  noisy.quantization_uT = 0;
  MagSim m2(noisy, Rng(2), Eigen::Vector3d(0, 20, -40), {});
  const Eigen::Vector3d mean = m2.errors().soft_iron * Eigen::Vector3d(0, 20, -40) + m2.errors().hard_iron_uT;
  for (int i = 0; i < 20000; ++i) s2 += (m2.measure(0.0, Eigen::Quaterniond::Identity()) - mean).squaredNorm();
  EXPECT_NEAR(std::sqrt(s2 / 60000), noisy.noise_sigma_uT, 0.02 * noisy.noise_sigma_uT + 0.005);
}

class GnssSimTest : public ::testing::Test {
protected:
  void SetUp() override {
    if (!std::filesystem::exists(base::geo::default_egm96_grid_path()))
      GTEST_SKIP() << base::geo::default_egm96_grid_path() << " is absent (Debian package proj-data)";
    geoid_.emplace();
  }
  base::geo::WorldFrame frame_{base::geo::Geodetic{43.7384, 7.4246}};
  std::optional<base::geo::Egm96Geoid> geoid_;
};

TEST_F(GnssSimTest, WhiteAndCorrelatedErrorsHaveTheirSigmas) {
  GnssOptions o;
  o.rate_hz = 1.0;
  o.horizontal_white_sigma_m = 0.0;
  o.vertical_white_sigma_m = 0.0;
  o.horizontal_correlated_sigma_m = 3.0;
  o.vertical_correlated_sigma_m = 5.0;
  o.correlation_time_s = 10.0;
  GnssSim gnss(o, Rng(7), frame_, *geoid_);
  TrajectoryState truth;
  truth.p_W_m = Eigen::Vector3d(100, 200, 30);
  std::vector<Eigen::Vector3d> err;
  for (int k = 0; k < 40000; ++k) {
    const auto fix = gnss.measure(k, truth);
    ASSERT_TRUE(fix);
    const Eigen::Vector2d xy = frame_.to_local_m({fix->lat_deg, fix->lon_deg});
    const double z = geoid_->msl_from_ellipsoid_m(fix->h_ellipsoid_m, fix->lat_deg, fix->lon_deg);
    err.push_back(Eigen::Vector3d(xy.x(), xy.y(), z) - truth.p_W_m);
  }
  Eigen::Vector3d s2 = Eigen::Vector3d::Zero();
  double c = 0;
  for (std::size_t i = 0; i < err.size(); ++i) {
    s2 += err[i].cwiseAbs2();
    if (i + 10 < err.size()) c += err[i].x() * err[i + 10].x();
  }
  const Eigen::Vector3d sigma = (s2 / static_cast<double>(err.size())).cwiseSqrt();
  EXPECT_NEAR(sigma.x(), 3.0, 0.3);
  EXPECT_NEAR(sigma.y(), 3.0, 0.3);
  EXPECT_NEAR(sigma.z(), 5.0, 0.5);
  EXPECT_NEAR(c / static_cast<double>(err.size() - 10) / (sigma.x() * sigma.x()), std::exp(-1.0), 0.07);
}

TEST_F(GnssSimTest, OutagesDropFixesAndVelocityIsInTrueEnu) {
  GnssOptions o;
  o.outages = {{10.0, 5.0}};
  o.velocity_sigma_m_s = 0.0;
  GnssSim gnss(o, Rng(8), frame_, *geoid_);
  TrajectoryState truth;
  truth.v_W_m_s = Eigen::Vector3d(0, 10, 0);  // grid north
  int fixes = 0;
  for (int k = 0; k < 30; ++k) {
    const auto fix = gnss.measure(k, truth);
    EXPECT_EQ(fix.has_value(), k < 10 || k >= 15) << k;
    if (!fix) continue;
    ++fixes;
    // Grid north is west of true north here (west of zone 32's central meridian, γ < 0), so a
    // grid-north velocity has a westward true component: v_E = 10 sin γ < 0.
    const double gamma = frame_.grid_convergence_rad({fix->lat_deg, fix->lon_deg});
    ASSERT_LT(gamma, 0.0);
    EXPECT_NEAR(fix->velocity_enu_m_s->x(), 10.0 * std::sin(gamma), 1e-9);
    EXPECT_NEAR(fix->velocity_enu_m_s->y(), 10.0 * std::cos(gamma), 1e-9);
    EXPECT_NEAR(fix->horizontal_accuracy_m, std::hypot(o.horizontal_white_sigma_m, o.horizontal_correlated_sigma_m), 1e-12);
  }
  EXPECT_EQ(fixes, 25);
}

TEST(CameraTimingSim, FramesComeAtTheRateWithJitteredStarts) {
  CameraOptions o;
  CameraTimingSim cam(o, Rng(9));
  double sum_dt = 0, sum_dev2 = 0, stamp2 = 0;
  FrameEvent prev = cam.next();
  constexpr int n = 20000;
  for (int i = 1; i < n; ++i) {
    const FrameEvent f = cam.next();
    EXPECT_EQ(f.frame_id, static_cast<std::uint64_t>(i));
    ASSERT_GT(f.true_start_s, prev.true_start_s);
    sum_dt += f.true_start_s - prev.true_start_s;
    const double dev = f.true_start_s - (o.first_frame_s + i / o.fps);
    sum_dev2 += dev * dev;
    stamp2 += f.stamp_error_s * f.stamp_error_s;
    EXPECT_DOUBLE_EQ(f.true_mid_s(), f.true_start_s + 0.004);
    prev = f;
  }
  EXPECT_NEAR(sum_dt / (n - 1), 1.0 / 30.0, 1e-6);
  EXPECT_NEAR(std::sqrt(sum_dev2 / (n - 1)), o.start_jitter_sigma_s, 0.05 * o.start_jitter_sigma_s);
  EXPECT_NEAR(std::sqrt(stamp2 / (n - 1)), o.timestamp_noise_sigma_s, 0.05 * o.timestamp_noise_sigma_s);
  CameraOptions bad;
  bad.exposure_s = 0.05;
  EXPECT_THROW(CameraTimingSim(bad, Rng(1)), std::invalid_argument);
}

TEST(DeviceClock, RunsAtItsDriftAndInverts) {
  const DeviceClock clock(5'000'000'000'000, 37.5);
  EXPECT_EQ(clock.device_ns(0), 5'000'000'000'000);
  // One hour of true time: 37.5 ppm of it is 135 ms.
  const std::int64_t hour = 3'600'000'000'000;
  EXPECT_EQ(clock.device_ns(hour) - clock.epoch_ns() - hour, 135'000'000);
  for (std::int64_t t : {std::int64_t{1}, std::int64_t{123'456'789}, hour, 10 * hour})
    EXPECT_NEAR(static_cast<double>(clock.true_ns(clock.device_ns(t))), static_cast<double>(t), 1.0);
}

TEST(DeliverySim, DelaysAreLatencyPlusJitterAndBurstsHoldSamples) {
  DeliveryOptions o{.latency_s = 0.002, .jitter_mean_s = 0.001, .burst_rate_hz = 0.0, .burst_mean_duration_s = 0.0};
  DeliverySim d(o, 1000, Rng(10));
  double sum = 0;
  std::int64_t last = 0;
  constexpr int n = 50000;
  for (int i = 0; i < n; ++i) {
    const std::int64_t t = i * 5'000'000LL;
    const std::int64_t h = d.host_ns(t);
    ASSERT_GE(h - 1000 - t, 2'000'000);
    ASSERT_GE(h, last);
    last = h;
    sum += static_cast<double>(h - 1000 - t) * 1e-9;
  }
  EXPECT_NEAR(sum / n, 0.003, 0.00005);

  DeliveryOptions bursty{.latency_s = 0.0, .jitter_mean_s = 0.0, .burst_rate_hz = 1.0, .burst_mean_duration_s = 0.1};
  DeliverySim b(bursty, 0, Rng(11));
  int held = 0;
  for (int i = 0; i < 20000; ++i) {
    const std::int64_t t = i * 5'000'000LL;
    if (b.host_ns(t) > t + 1'000'000) ++held;
  }
  // Held fraction ≈ burst rate × mean duration = 10 %.
  EXPECT_NEAR(held / 20000.0, 0.1, 0.03);
}

} // namespace
} // namespace ave::fusion::sim
