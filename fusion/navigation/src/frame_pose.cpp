#include "fusion/navigation/frame_pose.hpp"

#include "ave/base/core/so3.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace ave::fusion::navigation {
namespace {

// Rotation about z_B by `deg` (multiples of 90 exactly, so the matrices are exact integers).
Eigen::Matrix3d rot_z(int deg) {
  const int k = ((deg / 90) % 4 + 4) % 4;
  static constexpr int c[4] = {1, 0, -1, 0};
  static constexpr int s[4] = {0, 1, 0, -1};
  Eigen::Matrix3d m;
  m << c[k], -s[k], 0, s[k], c[k], 0, 0, 0, 1;
  return m;
}

} // namespace

Eigen::Isometry3d CameraExtrinsics::T_B_C() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_B_C;
  T.translation() = t_B_C_m;
  return T;
}

CameraExtrinsics CameraExtrinsics::android(CameraFacing facing, ScreenRotation rotation) {
  // Natural orientation: image right = x_B, image down = -y_B. Back camera: forward = -z_B, so
  // C = (x_B, -y_B, -z_B). Front camera: forward = +z_B with image down = -y_B; right-handedness
  // makes image right = -x_B (the unmirrored image, as stored), C = (-x_B, -y_B, z_B).
  // A device turned by θ counter-clockwise (seen from the front; Android reports the graphics'
  // rotation, which is this θ) sees the world's right/up at Rz(-θ) of its natural axes, so the
  // camera axes in B are Rz(-θ) applied to the natural ones.
  const Eigen::Matrix3d natural = facing == CameraFacing::back ? Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix()
                                                               : Eigen::Vector3d(-1, -1, 1).asDiagonal().toDenseMatrix();
  CameraExtrinsics e;
  e.R_B_C = rot_z(-static_cast<int>(rotation)) * natural;
  return e;
}

ScreenRotation screen_rotation_of(IosDeviceOrientation orientation) {
  switch (orientation) {
    case IosDeviceOrientation::portrait: return ScreenRotation::rotation_0;
    case IosDeviceOrientation::landscape_left: return ScreenRotation::rotation_90;
    case IosDeviceOrientation::portrait_upside_down: return ScreenRotation::rotation_180;
    case IosDeviceOrientation::landscape_right: return ScreenRotation::rotation_270;
  }
  throw std::invalid_argument("screen_rotation_of: unknown orientation");
}

CameraExtrinsics CameraExtrinsics::ios(CameraFacing facing, IosDeviceOrientation orientation) {
  // CoreMotion's device axes are Android's sensor axes, so only the orientation names differ.
  return android(facing, screen_rotation_of(orientation));
}

CameraExtrinsics CameraExtrinsics::from_matrix(const Eigen::Matrix3d& R_B_C, const Eigen::Vector3d& t_B_C_m) {
  if (!R_B_C.allFinite() || !t_B_C_m.allFinite() ||
      (R_B_C.transpose() * R_B_C - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      std::abs(R_B_C.determinant() - 1.0) > 1e-6) {
    throw std::invalid_argument("CameraExtrinsics: R_B_C is not a rotation or t_B_C is not finite");
  }
  CameraExtrinsics e;
  // A configured matrix with a few decimals is re-orthonormalised so that composed poses stay
  // rotations; an exact one (the platform tables) is kept bit for bit, so text round-trips.
  const bool exact = (R_B_C.transpose() * R_B_C - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-15;
  e.R_B_C = exact ? R_B_C : Eigen::Quaterniond(R_B_C).normalized().toRotationMatrix();
  e.t_B_C_m = t_B_C_m;
  return e;
}

Eigen::Vector3d specific_force_from_core_motion_g(const Eigen::Vector3d& acceleration_g, double gravity_m_s2) {
  return -gravity_m_s2 * acceleration_g;
}

FramePose compose_frame_pose(std::uint64_t frame_id, std::int64_t device_ns, const Eigen::Quaterniond& q_W_B,
                             const Eigen::Matrix3d& rotation_cov_W_rad2, const Eigen::Vector3d& p_W_B_m,
                             const Eigen::Matrix3d& position_cov_m2, const CameraExtrinsics& extrinsics,
                             std::string source) {
  const Eigen::Matrix3d R_W_B = q_W_B.normalized().toRotationMatrix();
  const Eigen::Matrix3d R_W_C = R_W_B * extrinsics.R_B_C;
  const Eigen::Vector3d lever_W = R_W_B * extrinsics.t_B_C_m;
  FramePose out;
  out.frame_id = frame_id;
  out.device_ns = device_ns;
  out.T_W_C.linear() = R_W_C;
  out.T_W_C.translation() = p_W_B_m + lever_W;
  out.source = std::move(source);
  // Exp(δθ_W) R_W_C = R_W_C Exp(R_C_W δθ_W): the camera-frame error is the world one rotated.
  const Eigen::Matrix3d Sw = 0.5 * (rotation_cov_W_rad2 + rotation_cov_W_rad2.transpose());
  const Eigen::Matrix3d Jp = -base::core::skew(lever_W);  // δp_W from δθ_W through the lever arm
  out.covariance.setZero();
  out.covariance.block<3, 3>(0, 0) = R_W_C.transpose() * Sw * R_W_C;
  out.covariance.block<3, 3>(3, 3) = 0.5 * (position_cov_m2 + position_cov_m2.transpose()) + Jp * Sw * Jp.transpose();
  const Eigen::Matrix3d cross = R_W_C.transpose() * Sw * Jp.transpose();  // cov(δθ_C, δp_W)
  out.covariance.block<3, 3>(0, 3) = cross;
  out.covariance.block<3, 3>(3, 0) = cross.transpose();
  return out;
}

} // namespace ave::fusion::navigation
