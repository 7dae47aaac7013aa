#include "fusion/navigation/frame_pose.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace ave::fusion {
namespace {

const Eigen::Vector3d kEast(1, 0, 0), kNorth(0, 1, 0), kUp(0, 0, 1);

// The attitude of a phone held upright in portrait in front of the user, who faces `facing`
// (a horizontal unit vector in W): screen towards the user, so z_B = -facing, y_B = up, x_B to
// the user's right; the phone then turned by `deg` counter-clockwise as the user sees it.
Eigen::Matrix3d upright_phone(const Eigen::Vector3d& facing, double deg) {
  const Eigen::Vector3d z_B = -facing;
  const Eigen::Vector3d y_B = kUp;
  const Eigen::Vector3d x_B = y_B.cross(z_B);
  Eigen::Matrix3d R_W_B;
  R_W_B << x_B, y_B, z_B;
  // Counter-clockwise seen from the front = positive about +z_B (which points at the user).
  return R_W_B * Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

void expect_axes(const Eigen::Matrix3d& R_W_C, const Eigen::Vector3d& x, const Eigen::Vector3d& y,
                 const Eigen::Vector3d& z) {
  EXPECT_LT((R_W_C.col(0) - x).norm(), 1e-12) << R_W_C;
  EXPECT_LT((R_W_C.col(1) - y).norm(), 1e-12) << R_W_C;
  EXPECT_LT((R_W_C.col(2) - z).norm(), 1e-12) << R_W_C;
}

TEST(CameraExtrinsics, AndroidBackCameraPortraitFacingNorth) {
  const auto e = navigation::CameraExtrinsics::android(navigation::CameraFacing::back, navigation::ScreenRotation::rotation_0);
  // Image right = east, image down = down, forward = north.
  expect_axes(upright_phone(kNorth, 0) * e.R_B_C, kEast, -kUp, kNorth);
  expect_axes(e.R_B_C, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 0, -1));
}

TEST(CameraExtrinsics, AndroidBackCameraEveryRotationKeepsTheImageUpright) {
  // Whatever the screen rotation, the image the user sees is upright: right = the user's right,
  // down = down, forward = where the back of the phone points.
  for (const auto r : {navigation::ScreenRotation::rotation_0, navigation::ScreenRotation::rotation_90, navigation::ScreenRotation::rotation_180,
                       navigation::ScreenRotation::rotation_270}) {
    const double deg = static_cast<double>(static_cast<int>(r));
    const auto e = navigation::CameraExtrinsics::android(navigation::CameraFacing::back, r);
    expect_axes(upright_phone(kNorth, deg) * e.R_B_C, kEast, -kUp, kNorth);
    expect_axes(upright_phone(kEast, deg) * e.R_B_C, -kNorth, -kUp, kEast);
    EXPECT_NEAR(e.R_B_C.determinant(), 1.0, 1e-15);
  }
}

TEST(CameraExtrinsics, AndroidLandscapeAxesInBody) {
  // rotation_90: top of the device to the left; the image's right is the device's bottom (-y_B)
  // and its down the device's left edge (-x_B).
  const auto e = navigation::CameraExtrinsics::android(navigation::CameraFacing::back, navigation::ScreenRotation::rotation_90);
  expect_axes(e.R_B_C, Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0, 0, -1));
  const auto f = navigation::CameraExtrinsics::android(navigation::CameraFacing::back, navigation::ScreenRotation::rotation_270);
  expect_axes(f.R_B_C, Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, -1));
}

TEST(CameraExtrinsics, FrontCameraLooksAtTheUser) {
  for (const auto r : {navigation::ScreenRotation::rotation_0, navigation::ScreenRotation::rotation_90, navigation::ScreenRotation::rotation_180,
                       navigation::ScreenRotation::rotation_270}) {
    const double deg = static_cast<double>(static_cast<int>(r));
    const auto e = navigation::CameraExtrinsics::android(navigation::CameraFacing::front, r);
    // The user faces north; the front camera looks south at them, image down = down, and (not
    // mirrored) image right = the camera's right = west.
    expect_axes(upright_phone(kNorth, deg) * e.R_B_C, -kEast, -kUp, -kNorth);
  }
  expect_axes(navigation::CameraExtrinsics::android(navigation::CameraFacing::front, navigation::ScreenRotation::rotation_0).R_B_C,
              Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 0, 1));
}

TEST(CameraExtrinsics, IosOrientationsMapToAndroidRotations) {
  EXPECT_EQ(navigation::screen_rotation_of(navigation::IosDeviceOrientation::portrait), navigation::ScreenRotation::rotation_0);
  EXPECT_EQ(navigation::screen_rotation_of(navigation::IosDeviceOrientation::landscape_left), navigation::ScreenRotation::rotation_90);
  EXPECT_EQ(navigation::screen_rotation_of(navigation::IosDeviceOrientation::portrait_upside_down), navigation::ScreenRotation::rotation_180);
  EXPECT_EQ(navigation::screen_rotation_of(navigation::IosDeviceOrientation::landscape_right), navigation::ScreenRotation::rotation_270);
  // UIDeviceOrientationLandscapeLeft: home button on the right, device turned counter-clockwise.
  const auto e = navigation::CameraExtrinsics::ios(navigation::CameraFacing::back, navigation::IosDeviceOrientation::landscape_left);
  expect_axes(upright_phone(kNorth, 90.0) * e.R_B_C, kEast, -kUp, kNorth);
  EXPECT_EQ(navigation::specific_force_from_core_motion_g(Eigen::Vector3d(0, 0, -1)), Eigen::Vector3d(0, 0, 9.80665));
}

TEST(CameraExtrinsics, FromMatrixValidates) {
  EXPECT_THROW(navigation::CameraExtrinsics::from_matrix(2.0 * Eigen::Matrix3d::Identity()), std::invalid_argument);
  EXPECT_THROW(navigation::CameraExtrinsics::from_matrix(Eigen::Vector3d(1, 1, -1).asDiagonal().toDenseMatrix()),
               std::invalid_argument);  // a reflection
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  EXPECT_LT((navigation::CameraExtrinsics::from_matrix(R).R_B_C - R).norm(), 1e-12);
}

TEST(FramePose, ComposesExtrinsicAndLeverArm) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.5, 1.0).normalized()));
  const auto e = navigation::CameraExtrinsics::from_matrix(
      navigation::CameraExtrinsics::android(navigation::CameraFacing::back, navigation::ScreenRotation::rotation_90).R_B_C, Eigen::Vector3d(0.01, 0.05, -0.004));
  const Eigen::Vector3d p(10, 20, 30);
  const navigation::FramePose f = navigation::compose_frame_pose(7, 123, q, Eigen::Matrix3d::Identity() * 1e-4, p,
                                         Eigen::Matrix3d::Identity() * 4.0, e, "test");
  const Eigen::Isometry3d T_W_B = Eigen::Translation3d(p) * q;
  EXPECT_LT((f.T_W_C.matrix() - (T_W_B * e.T_B_C()).matrix()).norm(), 1e-12);
  EXPECT_EQ(f.frame_id, 7u);
  EXPECT_EQ(f.device_ns, 123);
  EXPECT_EQ(f.source, "test");
}

// The covariance is J Σ Jᵀ of the composition; compare with finite differences of the actual
// composition under the documented perturbations (q_true = Exp(δθ_W) q, p_true = p + δp).
TEST(FramePose, CovarianceMatchesNumericalJacobian) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 0.4, -0.8).normalized()));
  const auto e = navigation::CameraExtrinsics::from_matrix(
      navigation::CameraExtrinsics::android(navigation::CameraFacing::front, navigation::ScreenRotation::rotation_0).R_B_C, Eigen::Vector3d(0.2, -0.1, 0.05));
  const Eigen::Vector3d p(1, 2, 3);
  Eigen::Matrix3d St;
  St << 4e-4, 1e-5, 0, 1e-5, 2e-4, -3e-5, 0, -3e-5, 9e-4;
  Eigen::Matrix3d Sp;
  Sp << 2.0, 0.1, 0, 0.1, 3.0, 0, 0, 0, 5.0;
  const navigation::FramePose f = navigation::compose_frame_pose(0, 0, q, St, p, Sp, e, "t");

  // Input error [δθ_W, δp] -> output error [δθ_C, δp_W_C].
  Eigen::Matrix<double, 6, 6> J;
  const double h = 1e-7;
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d(k) = h;
    const Eigen::Quaterniond qk = Eigen::Quaterniond(Eigen::AngleAxisd(d.head<3>().norm(), d.head<3>().norm() > 0 ? d.head<3>().normalized() : Eigen::Vector3d::UnitX().eval())) * q;
    const navigation::FramePose g = navigation::compose_frame_pose(0, 0, qk, St, p + d.tail<3>(), Sp, e, "t");
    const Eigen::AngleAxisd dr(f.T_W_C.linear().transpose() * g.T_W_C.linear());
    J.block<3, 1>(0, k) = dr.angle() * dr.axis() / h;
    J.block<3, 1>(3, k) = (g.T_W_C.translation() - f.T_W_C.translation()) / h;
  }
  Eigen::Matrix<double, 6, 6> S_in = Eigen::Matrix<double, 6, 6>::Zero();
  S_in.block<3, 3>(0, 0) = St;
  S_in.block<3, 3>(3, 3) = Sp;
  const Eigen::Matrix<double, 6, 6> expected = J * S_in * J.transpose();
  EXPECT_LT((f.covariance - expected).cwiseAbs().maxCoeff(), 1e-6) << f.covariance << "\n\n" << expected;
}

} // namespace
} // namespace ave::fusion
