// simulate(): the streams, their clocks and the truth agree with each other and with the sensor
// models; the same seed gives the same log, another seed another.
#include "ave/base/core/error.hpp"
#include "fusion/sim/sim_log_io.hpp"
#include "fusion/sim/simulator.hpp"
#include "sim_test_util.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace ave::fusion::sim {
namespace {

// Every error source off, so measurements equal the model's ideal.
SimOptions ideal(Scenario scenario, double duration_s) {
  SimOptions o{.scenario = scenario, .duration_s = duration_s, .seed = 3};
  o.gyro = GyroOptions{.noise_density_rad_s_sqrt_hz = 0, .bias_random_walk_rad_s2_sqrt_hz = 0, .bias_instability_rad_s = 0,
                       .turn_on_bias_sigma_rad_s = 0, .scale_factor_sigma = 0, .misalignment_sigma_rad = 0,
                       .quantization_rad_s = 0, .saturation_rad_s = 0};
  o.accel = AccelOptions{.noise_density_m_s2_sqrt_hz = 0, .bias_random_walk_m_s3_sqrt_hz = 0, .bias_instability_m_s2 = 0,
                         .turn_on_bias_sigma_m_s2 = 0, .scale_factor_sigma = 0, .misalignment_sigma_rad = 0,
                         .quantization_m_s2 = 0, .saturation_m_s2 = 0};
  o.mag.noise_sigma_uT = 0;
  o.mag.quantization_uT = 0;
  return o;
}

TEST(Simulate, TheSimpleCallGivesEveryStream) {
  AVE_REQUIRE_EGM96_GRID();
  const SimLog log = simulate(SimOptions{.scenario = Scenario::walk, .duration_s = 10, .seed = 1});
  EXPECT_EQ(log.gyro.size(), 2001u);  // 200 Hz, both ends
  EXPECT_EQ(log.accel.size(), 2001u);
  EXPECT_EQ(log.mag.size(), 500u);    // 50 Hz from 1.3 ms
  EXPECT_EQ(log.gnss.size(), 10u);    // 1 Hz from 0.25 s
  EXPECT_NEAR(static_cast<double>(log.frames.size()), 300.0, 1.0);
  EXPECT_EQ(log.frames.size(), log.frame_true_mid_ns.size());
  for (std::size_t i = 1; i < log.truth.size(); ++i) {
    ASSERT_GT(log.truth[i].true_ns, log.truth[i - 1].true_ns);
    ASSERT_GT(log.truth[i].device_ns, log.truth[i - 1].device_ns);
  }
  // Every IMU, mag and GNSS sample has its own truth row, found by its device time.
  for (const auto& g : log.gyro) ASSERT_EQ(log.truth_at_device(g.t.device_ns).device_ns, g.t.device_ns);
  for (const auto& m : log.mag) ASSERT_EQ(log.truth_at_device(m.t.device_ns).device_ns, m.t.device_ns);
  for (std::size_t i = 0; i < log.frames.size(); ++i) ASSERT_EQ(log.frame_truth(i).true_ns, log.frame_true_mid_ns[i]);
  EXPECT_THROW((void)log.truth_at_true(-1), std::out_of_range);
  EXPECT_THROW((void)log.frame_truth(log.frames.size()), std::out_of_range);
}

TEST(Simulate, ImuAtRestReadsGravityUpAndZeroRate) {
  AVE_REQUIRE_EGM96_GRID();
  const SimLog log = simulate(ideal(Scenario::stationary, 5.0));
  const double g = log.params.gravity_m_s2;
  EXPECT_NEAR(g, 9.8050, 0.0005);  // normal gravity at 43.7° N
  for (std::size_t i = 0; i < log.accel.size(); ++i) {
    const TruthSample t = log.truth_at_device(log.accel[i].t.device_ns);
    const Eigen::Vector3d expected = t.q_W_B.conjugate() * Eigen::Vector3d(0, 0, g);
    ASSERT_LT((log.accel[i].f_B_m_s2 - expected).norm(), 1e-12);
    ASSERT_EQ(log.gyro[i].omega_B_rad_s, Eigen::Vector3d::Zero());
  }
  // Tilted a little: gravity shows on every axis.
  EXPECT_GT(std::abs(log.accel[0].f_B_m_s2.x()), 0.1);
  EXPECT_GT(std::abs(log.accel[0].f_B_m_s2.y()), 0.1);
}

TEST(Simulate, IdealImuAndMagReadTheTrueMotionWhileWalking) {
  AVE_REQUIRE_EGM96_GRID();
  const SimLog log = simulate(ideal(Scenario::walk, 20.0));
  const Eigen::Vector3d g_up(0, 0, log.params.gravity_m_s2);
  for (std::size_t i = 0; i < log.accel.size(); ++i) {
    const TruthSample t = log.truth_at_device(log.accel[i].t.device_ns);
    ASSERT_LT((log.accel[i].f_B_m_s2 - t.q_W_B.conjugate() * (t.a_W_m_s2 + g_up)).norm(), 1e-12);
    ASSERT_LT((log.gyro[i].omega_B_rad_s - t.omega_B_rad_s).norm(), 1e-15);
  }
  // The magnetometer: S · R_W_Bᵀ (B_W + disturbances) + h, at each sample's truth.
  const MagSim reference(log.options.mag, Rng(1), log.params.earth_field_W_uT, log.params.mag_disturbances);
  for (const auto& m : log.mag) {
    const TruthSample t = log.truth_at_device(m.t.device_ns);
    const double t_s = static_cast<double>(t.true_ns) * 1e-9;
    const Eigen::Vector3d expected =
        log.params.mag.soft_iron * (t.q_W_B.conjugate() * reference.field_W_uT(t_s)) + log.params.mag.hard_iron_uT;
    ASSERT_LT((m.m_B_uT - expected).norm(), 1e-12);
  }
  // The field in W is the ENU field turned by the grid convergence (about -1.1° at Monaco).
  EXPECT_NEAR(log.params.grid_convergence_rad * 180 / 3.14159265358979, -1.08, 0.05);
  EXPECT_NEAR(log.params.earth_field_W_uT.norm(), log.params.earth_field_enu_uT.norm(), 1e-12);
  EXPECT_NEAR(std::atan2(log.params.earth_field_W_uT.x(), log.params.earth_field_W_uT.y()) -
                  std::atan2(log.params.earth_field_enu_uT.x(), log.params.earth_field_enu_uT.y()),
              -log.params.grid_convergence_rad, 1e-12);
  // WMM2025 at Monaco: ~47 µT, dipping ~60° (close to the documented fallback value).
  EXPECT_LT((log.params.earth_field_enu_uT - SimOptions{}.earth_field_enu_uT).norm(), 0.5);
  SimOptions fixed = ideal(Scenario::stationary, 1.0);
  fixed.earth_field_from_wmm = false;
  fixed.earth_field_enu_uT = Eigen::Vector3d(0, 20, -40);
  EXPECT_EQ(simulate(fixed).params.earth_field_enu_uT, Eigen::Vector3d(0, 20, -40));
}

TEST(Simulate, GnssNoiseMatchesItsSigmaAndReportedAccuracy) {
  AVE_REQUIRE_EGM96_GRID();
  SimOptions o{.scenario = Scenario::stationary, .duration_s = 600, .seed = 4};
  o.gnss.rate_hz = 10.0;
  o.gnss.horizontal_correlated_sigma_m = 0;
  o.gnss.vertical_correlated_sigma_m = 0;
  o.gnss.horizontal_white_sigma_m = 2.0;
  o.gnss.vertical_white_sigma_m = 3.0;
  o.gnss.reported_accuracy_scale = 0.8;
  const SimLog log = simulate(o);
  ASSERT_EQ(log.gnss.size(), 5998u);  // 10 Hz from 0.25 s to 599.85 s
  const base::geo::WorldFrame frame(o.anchor);
  const base::geo::Egm96Geoid geoid;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum2 = Eigen::Vector3d::Zero();
  for (const auto& f : log.gnss) {
    const TruthSample t = log.truth_at_device(f.t.device_ns);
    const Eigen::Vector2d xy = frame.to_local_m({f.lat_deg, f.lon_deg});
    const Eigen::Vector3d e(xy.x() - t.p_W_m.x(), xy.y() - t.p_W_m.y(),
                            geoid.msl_from_ellipsoid_m(f.h_ellipsoid_m, f.lat_deg, f.lon_deg) - t.p_W_m.z());
    sum += e;
    sum2 += e.cwiseAbs2();
    ASSERT_DOUBLE_EQ(f.horizontal_accuracy_m, 1.6);
    ASSERT_DOUBLE_EQ(f.vertical_accuracy_m, 2.4);
    // Latency: delivered after the epoch.
    ASSERT_GE(f.t.host_ns - log.params.host_epoch_ns - t.true_ns, 150'000'000);
  }
  const Eigen::Vector3d mean = sum / 5998.0, sigma = (sum2 / 5998.0 - mean.cwiseAbs2()).cwiseSqrt();
  EXPECT_NEAR(sigma.x(), 2.0, 0.2);
  EXPECT_NEAR(sigma.y(), 2.0, 0.2);
  EXPECT_NEAR(sigma.z(), 3.0, 0.3);
  EXPECT_LT(mean.head<2>().norm(), 0.15);
  // h_ellipsoid = h_msl + N: Monaco's undulation is ~ +49 m.
  EXPECT_NEAR(log.params.geoid_undulation_m, 49.0, 2.0);
}

TEST(Simulate, DeviceClockDriftIsRecoverableFromTheSamples) {
  AVE_REQUIRE_EGM96_GRID();
  SimOptions o{.scenario = Scenario::stationary, .duration_s = 300, .seed = 5};
  o.imu_delivery.burst_rate_hz = 0;
  const SimLog log = simulate(o);
  ASSERT_GT(std::abs(log.params.clock_drift_ppm), 0.5);
  // Least-squares slope of device time against host (arrival) time over the gyro stream.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(log.gyro.size());
  for (const auto& g : log.gyro) {
    const double x = static_cast<double>(g.t.host_ns - log.params.host_epoch_ns) * 1e-9;
    const double y = static_cast<double>(g.t.device_ns - log.params.device_epoch_ns) * 1e-9;
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  EXPECT_NEAR((slope - 1.0) * 1e6, log.params.clock_drift_ppm, 0.05);
  // Arrivals: in order, never before latency after the sample.
  for (std::size_t i = 0; i < log.gyro.size(); ++i) {
    const TruthSample t = log.truth_at_device(log.gyro[i].t.device_ns);
    ASSERT_GE(log.gyro[i].t.host_ns - log.params.host_epoch_ns - t.true_ns, 1'000'000);
    if (i > 0) {
      ASSERT_GE(log.gyro[i].t.host_ns, log.gyro[i - 1].t.host_ns);
    }
  }
}

TEST(Simulate, OutagesAndDisturbancesComeFromTheOptions) {
  AVE_REQUIRE_EGM96_GRID();
  SimOptions o{.scenario = Scenario::vehicle, .duration_s = 180, .seed = 6};
  o.gnss.outages = {{20.0, 30.0}};
  const SimLog with = simulate(o);
  for (const auto& f : with.gnss) {
    const double t_s = static_cast<double>(with.truth_at_device(f.t.device_ns).true_ns) * 1e-9;
    ASSERT_FALSE(t_s >= 20.0 && t_s < 50.0) << t_s;
  }
  EXPECT_EQ(with.gnss.size(), 150u);
  EXPECT_EQ(with.params.mag_disturbances.size(), 3u);  // one per started minute
  o.mag.random_disturbances = false;
  EXPECT_TRUE(simulate(o).params.mag_disturbances.empty());
}

TEST(Simulate, SameSeedSameBytesOtherSeedOtherBytes) {
  AVE_REQUIRE_EGM96_GRID();
  const ave::test::ScratchDir dir;
  const SimOptions o{.scenario = Scenario::pan, .duration_s = 20, .seed = 42};
  write_sim_log(simulate(o), dir / "a");
  write_sim_log(simulate(o), dir / "b");
  SimOptions other = o;
  other.seed = 43;
  write_sim_log(simulate(other), dir / "c");
  for (const char* f : {"gyro.csv", "accel.csv", "mag.csv", "gnss.csv", "frames.csv", "truth.csv", "meta.json"}) {
    const std::string a = test::slurp(dir / "a" / f);
    ASSERT_GT(a.size(), 100u) << f;
    EXPECT_EQ(a, test::slurp(dir / "b" / f)) << f;
    EXPECT_NE(a, test::slurp(dir / "c" / f)) << f;
  }
}

TEST(Simulate, RejectsBadOptions) {
  EXPECT_THROW(simulate(SimOptions{.duration_s = -1}), std::invalid_argument);
  SimOptions o;
  o.accel.rate_hz = 100;
  EXPECT_THROW(simulate(o), std::invalid_argument);
  AVE_REQUIRE_EGM96_GRID();
  SimOptions bad_gnss{.duration_s = 1};
  bad_gnss.gnss.rate_hz = 100;
  EXPECT_THROW(simulate(bad_gnss), std::invalid_argument);
  SimOptions no_geoid{.duration_s = 1};
  no_geoid.geoid_grid = "/nonexistent/egm96.gtx";
  EXPECT_THROW(simulate(no_geoid), ave::base::core::InputError);
}

} // namespace
} // namespace ave::fusion::sim
