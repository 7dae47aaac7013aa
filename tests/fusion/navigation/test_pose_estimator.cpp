// The façade end to end on a synthetic capture: a phone held upright, turning in place at a
// constant rate, its own IMU and GNSS on one clock, a camera on a second device with its own
// clock (offset and drift), every sample delivered late by a random delay and fed in arrival
// order, as a daemon sees it.
#include "fusion/navigation/pose_estimator.hpp"

#include "ave/base/core/error.hpp"
#include "nav_sim.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <variant>

namespace ave::fusion {
namespace {

namespace fs = std::filesystem;
using test::kS;

constexpr double kUndulation_m = 48.0;
const base::geo::Geodetic kAnchor{47.0, 8.0};  // UTM 32: γ ≈ -0.73°

void put_be(std::vector<unsigned char>& out, std::uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) out.push_back(static_cast<unsigned char>(v >> (8 * i)));
}

// A 3° x 3° GTX grid with a constant undulation around the anchor.
fs::path write_geoid(const fs::path& dir) {
  std::vector<unsigned char> b;
  for (double d : {45.5, 6.5, 0.5, 0.5}) put_be(b, std::bit_cast<std::uint64_t>(d), 8);
  put_be(b, 7, 4);
  put_be(b, 7, 4);
  for (int i = 0; i < 49; ++i) put_be(b, std::bit_cast<std::uint32_t>(static_cast<float>(kUndulation_m)), 4);
  const fs::path p = dir / "const.gtx";
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  return p;
}

struct Truth {
  double omega = 0.2;  // rad/s about up
  base::geo::Geodetic where{47.0005, 8.0008};
  double h_ellipsoid_m = 500.0;
  // Upright portrait phone facing north, turned by omega·t about up (counter-clockwise from above).
  Eigen::Matrix3d R_ENU_B(double t) const {
    Eigen::Matrix3d R0;
    R0 << Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, -1, 0);
    return Eigen::AngleAxisd(omega * t, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R0;
  }
};

// Device clocks: imu device time = t; camera device time = 3 s + t (1 + 20 ppm); host = 1000 s + t.
std::int64_t host_of(double t) { return 1000 * kS + test::to_ns(t); }
std::int64_t cam_of(double t) { return 3 * kS + test::to_ns(t * (1.0 + 20e-6)); }

struct Arrival {
  std::int64_t host_ns;
  std::uint64_t order;
  std::variant<base::core::GyroSample, base::core::AccelSample, base::core::MagSample, base::core::GnssFix, base::core::FrameTiming> sample;
};

const orientation::MagneticReference kField{50.0, 1.0, 0.0};

std::vector<Arrival> make_capture(const Truth& truth, double seconds, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Arrival> out;
  std::uint64_t order = 0;
  auto delay = [&](double mean_ns) { return static_cast<std::int64_t>(-mean_ns * std::log1p(-test::uniform01(rng))); };
  const Eigen::Vector3d m_W = kField.total_uT * Eigen::Vector3d(0, std::cos(kField.inclination_rad), -std::sin(kField.inclination_rad));
  for (int k = 0; k <= static_cast<int>(seconds * 200); ++k) {
    const double t = k / 200.0;
    const std::int64_t d = test::to_ns(t);
    const Eigen::Matrix3d R = truth.R_ENU_B(t);
    base::core::GyroSample g;
    g.t = {d, host_of(t) + delay(4e6)};
    g.omega_B_rad_s = R.transpose() * Eigen::Vector3d(0, 0, truth.omega);
    out.push_back({g.t.host_ns, order++, g});
    base::core::AccelSample a;
    a.t = {d, host_of(t) + delay(4e6)};
    a.f_B_m_s2 = R.transpose() * Eigen::Vector3d(0, 0, 9.80665) + 0.01 * test::gauss3(rng);
    out.push_back({a.t.host_ns, order++, a});
    if (k % 4 == 0) {
      base::core::MagSample m;
      m.t = {d, host_of(t) + delay(4e6)};
      m.m_B_uT = R.transpose() * m_W;
      out.push_back({m.t.host_ns, order++, m});
    }
    if (k % 200 == 0) {
      base::core::GnssFix f;
      f.t = {d, host_of(t) + 300'000'000 + delay(50e6)};  // receivers report ~0.3 s late
      f.lat_deg = truth.where.lat_deg + 1.5 / 111'000.0 * test::gauss(rng);
      f.lon_deg = truth.where.lon_deg + 1.5 / 76'000.0 * test::gauss(rng);
      f.h_ellipsoid_m = truth.h_ellipsoid_m + 2.0 * test::gauss(rng);
      f.horizontal_accuracy_m = 1.5;
      f.vertical_accuracy_m = 2.0;
      out.push_back({f.t.host_ns, order++, f});
    }
  }
  for (int k = 0; k < static_cast<int>(seconds * 30); ++k) {
    const double t0 = 0.5 + k / 30.0 + 0.0013;  // exposure start, off the IMU grid
    base::core::FrameTiming fr;
    fr.frame_id = static_cast<std::uint64_t>(k);
    fr.exposure_ns = 10'000'000;
    // Host stamps of frames must carry no constant latency: a clock model cannot tell a constant
    // delay from an offset (see docs/SENSOR_AXES.md).
    fr.exposure_start = {cam_of(t0), host_of(t0) + delay(5e6)};
    out.push_back({fr.exposure_start.host_ns, order++, fr});
  }
  std::sort(out.begin(), out.end(), [](const Arrival& a, const Arrival& b) {
    return a.host_ns != b.host_ns ? a.host_ns < b.host_ns : a.order < b.order;
  });
  return out;
}

void feed(navigation::PoseEstimator& est, const std::vector<Arrival>& capture) {
  for (const Arrival& a : capture) {
    std::visit(
        [&](const auto& s) {
          using T = std::decay_t<decltype(s)>;
          if constexpr (std::is_same_v<T, base::core::GyroSample>) est.add_gyro("phone", s);
          else if constexpr (std::is_same_v<T, base::core::AccelSample>) est.add_accel("phone", s);
          else if constexpr (std::is_same_v<T, base::core::MagSample>) est.add_mag("phone", s);
          else if constexpr (std::is_same_v<T, base::core::GnssFix>) est.add_gnss("phone", s);
          else est.add_frame("camera", s);
        },
        a.sample);
  }
}

class PoseEstimatorTest : public ::testing::Test {
protected:
  void SetUp() override { geoid_ = std::make_shared<base::geo::Egm96Geoid>(write_geoid(dir_.path())); }
  navigation::PoseEstimatorOptions options() const {
    navigation::PoseEstimatorOptions o;
    o.imu_device = "phone";
    return o;
  }
  navigation::PoseEstimator make(navigation::PoseEstimatorOptions o) const {
    navigation::PoseEstimator est(std::move(o), base::geo::WorldFrame(kAnchor), geoid_);
    est.set_magnetic_reference(kField);
    return est;
  }
  ave::test::ScratchDir dir_;
  std::shared_ptr<base::geo::Egm96Geoid> geoid_;
};

double angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / std::numbers::pi;
}

TEST_F(PoseEstimatorTest, FramePosesFromInterleavedDelayedStreams) {
  const Truth truth;
  const auto capture = make_capture(truth, 40.0, 1);
  navigation::PoseEstimator est = make(options());
  feed(est, capture);
  std::vector<navigation::FramePose> poses = est.take_poses();
  const auto rest = est.finish();
  poses.insert(poses.end(), rest.begin(), rest.end());
  ASSERT_GT(poses.size(), 1100u);  // 1200 frames; the first ones precede the first fix
  EXPECT_EQ(est.warnings().samples_from_other_devices, 0u);
  EXPECT_EQ(est.warnings().times_unmapped, 0u);

  const base::geo::WorldFrame world(kAnchor);
  const Eigen::Vector2d xy = world.to_local_m(truth.where);
  const Eigen::Vector3d p_true(xy.x(), xy.y(), truth.h_ellipsoid_m - kUndulation_m);
  const double gamma = world.grid_convergence_rad(kAnchor);
  const Eigen::Matrix3d R_W_ENU = Eigen::AngleAxisd(gamma, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d R_B_C = options().extrinsics.R_B_C;

  std::size_t checked = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const navigation::FramePose& f = poses[i];
    EXPECT_EQ(f.source, "fusion:forward");
    // The frame's mid-exposure in IMU time, from the camera clock through the host clock.
    const double t0 = 0.5 + static_cast<double>(f.frame_id) / 30.0 + 0.0013;
    const double t_mid = t0 + 0.005 / (1.0 + 20e-6);
    EXPECT_NEAR(static_cast<double>(f.device_ns) * 1e-9, t_mid, 1e-3);
    const double t = static_cast<double>(f.device_ns) * 1e-9;
    if (t < 15.0) continue;  // heading and position settle
    ++checked;
    EXPECT_LT((f.T_W_C.translation() - p_true).norm(), 4.0) << "frame " << f.frame_id;
    const Eigen::Matrix3d R_true = R_W_ENU * truth.R_ENU_B(t) * R_B_C;
    EXPECT_LT(angle_deg(f.T_W_C.linear(), R_true), 3.0) << "frame " << f.frame_id;
    // Relative rotation between consecutive frames: the interpolation at mid-exposure.
    if (i > 0 && poses[i - 1].frame_id + 1 == f.frame_id) {
      const navigation::FramePose& g = poses[i - 1];
      const double tg = static_cast<double>(g.device_ns) * 1e-9;
      const Eigen::Matrix3d rel = g.T_W_C.linear().transpose() * f.T_W_C.linear();
      const Eigen::Matrix3d rel_true = (R_W_ENU * truth.R_ENU_B(tg) * R_B_C).transpose() * R_true;
      EXPECT_LT(angle_deg(rel, rel_true), 0.05) << "frame " << f.frame_id;
    }
    // Covariance: symmetric, positive on the diagonal, finite.
    EXPECT_TRUE(f.covariance.allFinite());
    EXPECT_LT((f.covariance - f.covariance.transpose()).cwiseAbs().maxCoeff(), 1e-12);
    for (int k = 0; k < 6; ++k) EXPECT_GT(f.covariance(k, k), 0.0);
  }
  EXPECT_GT(checked, 700u);
  ASSERT_NE(est.clock("camera"), nullptr);
  EXPECT_NEAR(est.clock("camera")->drift_ppm(), -20.0, 5.0);  // host runs slower than the camera clock
}

TEST_F(PoseEstimatorTest, PoseForIsAvailableOnlyInsideTheFilters) {
  const Truth truth;
  const auto capture = make_capture(truth, 20.0, 2);
  navigation::PoseEstimator est = make(options());
  feed(est, capture);
  base::core::FrameTiming fr;
  fr.frame_id = 99;
  fr.exposure_ns = 0;
  fr.exposure_start = {cam_of(15.0), 0};
  const auto pose = est.pose_for("camera", fr);
  ASSERT_TRUE(pose.has_value());
  EXPECT_NEAR(static_cast<double>(pose->device_ns) * 1e-9, 15.0, 1e-3);
  fr.exposure_start = {cam_of(25.0), 0};
  EXPECT_FALSE(est.pose_for("camera", fr).has_value());
  EXPECT_FALSE(est.pose_for("unknown-device", fr).has_value());
}

TEST_F(PoseEstimatorTest, OfflineSmoothedPosesAndDeterminism) {
  const Truth truth;
  const auto capture = make_capture(truth, 30.0, 3);
  auto run = [&] {
    navigation::PoseEstimatorOptions o = options();
    o.offline = true;
    o.max_pending_frames = 200;
    navigation::PoseEstimator est = make(o);
    feed(est, capture);
    return est.finish();
  };
  const auto a = run();
  const auto b = run();
  ASSERT_GT(a.size(), 800u);
  ASSERT_EQ(a.size(), b.size());
  std::uint64_t ha = 1469598103934665603ull, hb = ha;
  auto mix = [](std::uint64_t& h, const navigation::FramePose& f) {
    for (int i = 0; i < 16; ++i) {
      std::uint64_t bits = 0;
      std::memcpy(&bits, f.T_W_C.matrix().data() + i, sizeof bits);
      h = (h ^ bits) * 1099511628211ull;
    }
  };
  for (const navigation::FramePose& f : a) mix(ha, f);
  for (const navigation::FramePose& f : b) mix(hb, f);
  EXPECT_EQ(ha, hb);
  for (const navigation::FramePose& f : a) EXPECT_EQ(f.source, "fusion:smoothed");
}

TEST_F(PoseEstimatorTest, SamplesFromOtherDevicesAreCounted) {
  navigation::PoseEstimator est = make(options());
  est.add_gyro("other", base::core::GyroSample{});
  est.add_accel("other", base::core::AccelSample{});
  est.add_mag("other", base::core::MagSample{});
  EXPECT_EQ(est.warnings().samples_from_other_devices, 3u);
  base::core::GnssFix f;
  f.t = {5, 6};
  est.add_gnss("gps", f);  // no IMU clock yet
  EXPECT_EQ(est.warnings().times_unmapped, 1u);
}

TEST(PoseEstimatorOptions, RoundTrip) {
  navigation::PoseEstimatorOptions o;
  o.imu_device = "pixel7";
  o.offline = true;
  o.extrinsics = navigation::CameraExtrinsics::android(navigation::CameraFacing::back, navigation::ScreenRotation::rotation_270);
  o.extrinsics.t_B_C_m = {0.01, 0.02, -0.003};
  o.clock.window_ns = 20 * kS;
  o.navigation.outage_s = 7.5;
  const std::string text = o.to_string();
  const navigation::PoseEstimatorOptions p = navigation::PoseEstimatorOptions::parse(text);
  EXPECT_EQ(p.to_string(), text);
  EXPECT_EQ(p.imu_device, "pixel7");
  EXPECT_EQ(p.extrinsics.R_B_C, o.extrinsics.R_B_C);
  EXPECT_EQ(p.clock.window_ns, 20 * kS);
  EXPECT_EQ(p.navigation.outage_s, 7.5);
  EXPECT_THROW(navigation::PoseEstimatorOptions::parse("navigation.bogus=1\n"), base::core::InputError);
  EXPECT_THROW(navigation::PoseEstimatorOptions::parse("extrinsics.R_B_C=1 0 0 0 1 0 0 0\n"), base::core::InputError);
  EXPECT_THROW(navigation::PoseEstimatorOptions::parse("extrinsics.R_B_C=2 0 0 0 1 0 0 0 1\n"), base::core::InputError);
}

} // namespace
} // namespace ave::fusion
