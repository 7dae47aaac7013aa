#pragma once
// Camera poses for frames, and the camera-to-body extrinsics of the platforms AVE knows.
// Axes and figures: docs/SENSOR_AXES.md.
//
// Camera frame C is OpenCV's (x right, y down, z forward) for the image as stored upright (after
// the EXIF orientation), i.e. as the user saw it on the screen in the capture's screen rotation.
// Body frame B is the device's sensor frame: Android's sensor axes and iOS CoreMotion's device
// axes are the same (x right, y up along the screen, z out of the screen, in the natural/portrait
// orientation); the back camera looks along -z_B, the front camera along +z_B.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <string>

namespace ave::fusion::navigation {

// Android's Display.getRotation(): the rotation of the drawn graphics, which is opposite to the
// device's physical rotation. rotation_90: the device turned 90° counter-clockwise (seen from the
// front) from its natural orientation, its top pointing left.
enum class ScreenRotation { rotation_0 = 0, rotation_90 = 90, rotation_180 = 180, rotation_270 = 270 };

// UIDeviceOrientation (not UIInterfaceOrientation, whose landscape names are swapped).
// landscape_left: home button (bottom) on the right, top pointing left = Android rotation_90.
enum class IosDeviceOrientation { portrait, landscape_left, portrait_upside_down, landscape_right };

enum class CameraFacing { back, front };

struct CameraExtrinsics {
  Eigen::Matrix3d R_B_C = Eigen::Matrix3d::Identity();  // camera axes in body coordinates (columns)
  Eigen::Vector3d t_B_C_m = Eigen::Vector3d::Zero();    // camera centre in body coordinates (lever arm)

  Eigen::Isometry3d T_B_C() const;

  // The extrinsic of a phone/tablet camera for an Android device (sensor axes) in a screen
  // rotation; lever arm zero.
  static CameraExtrinsics android(CameraFacing facing, ScreenRotation rotation);
  // The same for an iOS device (CoreMotion device axes).
  static CameraExtrinsics ios(CameraFacing facing, IosDeviceOrientation orientation);
  // From a configured rotation matrix; throws std::invalid_argument unless it is a proper rotation
  // (orthonormal to 1e-6, determinant +1) and the lever arm is finite.
  static CameraExtrinsics from_matrix(const Eigen::Matrix3d& R_B_C, const Eigen::Vector3d& t_B_C_m = Eigen::Vector3d::Zero());
};

ScreenRotation screen_rotation_of(IosDeviceOrientation orientation);

// CoreMotion's CMAccelerometerData reports acceleration in g with gravity included and the
// opposite sign of Android's specific force (a device lying face up reads z = -1). Returns the
// specific force AVE's samples carry (m/s², +g up at rest) in the same device axes.
Eigen::Vector3d specific_force_from_core_motion_g(const Eigen::Vector3d& acceleration_g, double gravity_m_s2 = 9.80665);

// A camera pose: T_W_C at the frame's mid-exposure, with its covariance.
// Covariance: 6x6 on the tangent space, rotation first, then translation:
//   ξ = [δθ_C, δp_W], true R_W_C = R_W_C · Exp(δθ_C) (rotation error in camera axes, rad),
//   true p_W_C = p_W_C + δp_W (position error of the camera centre in W, m).
struct FramePose {
  std::uint64_t frame_id = 0;
  std::int64_t device_ns = 0;  // mid-exposure, IMU device clock
  Eigen::Isometry3d T_W_C = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
  std::string source;  // what produced it, e.g. "fusion:forward", "fusion:smoothed"
};

// T_W_C = T_W_B · T_B_C from the body attitude q_W_B with its world-frame rotation covariance
// (δθ_W, q_true = Exp(δθ_W) ⊗ q, as the orientation filter reports it), the body position p_W_B
// with its covariance, and the extrinsic. The lever arm couples rotation and position errors:
// δp_W = δp_B - [R_W_B t_B_C]x δθ_W.
FramePose compose_frame_pose(std::uint64_t frame_id, std::int64_t device_ns, const Eigen::Quaterniond& q_W_B,
                             const Eigen::Matrix3d& rotation_cov_W_rad2, const Eigen::Vector3d& p_W_B_m,
                             const Eigen::Matrix3d& position_cov_m2, const CameraExtrinsics& extrinsics,
                             std::string source);

} // namespace ave::fusion::navigation
