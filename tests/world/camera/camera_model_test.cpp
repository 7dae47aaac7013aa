#include "ave/base/geo/world_frame.hpp"
#include "ave/world/camera/camera_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace {

using ave::world::camera::CameraIntrinsics;
using ave::world::camera::CameraPose;
using ave::world::camera::PeopleAngles;
constexpr double deg = std::numbers::pi / 180.0;

TEST(CameraIntrinsics, FromHfovGivesTheFieldOfViewBack) {
  const auto c = CameraIntrinsics::from_hfov(1920, 1080, 60.0);
  EXPECT_NEAR(c.hfov_deg(), 60.0, 1e-12);
  EXPECT_NEAR(c.fx_px, 960.0 / std::tan(30.0 * deg), 1e-9);
  EXPECT_DOUBLE_EQ(c.cx_px, 960.0);
  EXPECT_DOUBLE_EQ(c.cy_px, 540.0);
  EXPECT_NEAR(c.vfov_deg(), 2 * std::atan(540.0 / c.fy_px) / deg, 1e-12);
  EXPECT_THROW(CameraIntrinsics::from_hfov(0, 10, 60), std::invalid_argument);
  EXPECT_THROW(CameraIntrinsics::from_hfov(10, 10, 180), std::invalid_argument);
  EXPECT_THROW(CameraIntrinsics::from_hfov(10, 10, 0), std::invalid_argument);
}

TEST(CameraIntrinsics, ProjectAndUnprojectAreInverseWithDistortion) {
  auto c = CameraIntrinsics::from_hfov(3264, 2448, 60.0);
  c.k1 = 0.0885146;
  c.k2 = -0.2324428;  // the OpenSfM Berlin iPhone 4S
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(0, 3264), uy(0, 2448);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d px(ux(rng), uy(rng));
    const Eigen::Vector3d ray = c.unproject(px);
    EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
    const auto back = c.project(ray * 7.5);
    ASSERT_TRUE(back);
    EXPECT_NEAR((*back - px).norm(), 0.0, 1e-6) << px.transpose();
  }
  EXPECT_FALSE(c.project(Eigen::Vector3d(0, 0, -1)));
  EXPECT_FALSE(c.project(Eigen::Vector3d(1, 0, 0)));
}

TEST(CameraIntrinsics, DistortionMovesPointsRadially) {
  CameraIntrinsics c = CameraIntrinsics::from_hfov(1000, 1000, 90);
  c.k1 = 0.1;
  const auto p = c.project(Eigen::Vector3d(0.5, 0.0, 1.0));
  ASSERT_TRUE(p);
  // x_d = 0.5 (1 + 0.1 * 0.25) = 0.5125
  EXPECT_NEAR(p->x(), 500 + 500 * 0.5125, 1e-9);
  EXPECT_NEAR(p->y(), 500, 1e-12);
}

TEST(CameraIntrinsics, ScaledKeepsTheRays) {
  auto c = CameraIntrinsics::from_hfov(4000, 3000, 70);
  const auto s = c.scaled_to(1000, 750);
  const Eigen::Vector3d p(1.0, -0.5, 4.0);
  EXPECT_NEAR((*c.project(p) / 4.0 - *s.project(p)).norm(), 0.0, 1e-9);
}

TEST(PeopleAngles, ZeroLooksTrueNorthLevel) {
  // At a point whose grid north is 2° clockwise of true north, true north has grid azimuth -2°.
  const double gamma = 2.0 * deg;
  const Eigen::Quaterniond q = ave::world::camera::rotation_from_people_angles({0, 0, 0}, gamma);
  CameraPose pose{q, Eigen::Vector3d::Zero()};
  const auto axis = ave::world::camera::optical_axis_direction(pose);
  EXPECT_NEAR(axis.azimuth_grid_deg, 358.0, 1e-9);
  EXPECT_NEAR(axis.elevation_deg, 0.0, 1e-12);
  // Image x points east-ish (grid), image y down.
  EXPECT_NEAR((q * Eigen::Vector3d::UnitY() - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, 1e-12);
  EXPECT_GT((q * Eigen::Vector3d::UnitX()).x(), 0.99);
}

TEST(PeopleAngles, PitchUpAndRollClockwise) {
  const Eigen::Quaterniond q = ave::world::camera::rotation_from_people_angles({90, 20, 0}, 0.0);
  const auto axis = ave::world::camera::optical_axis_direction({q, Eigen::Vector3d::Zero()});
  EXPECT_NEAR(axis.azimuth_grid_deg, 90.0, 1e-9);  // east
  EXPECT_NEAR(axis.elevation_deg, 20.0, 1e-9);
  // Roll +30 clockwise seen from behind: the image's right edge dips, so x_C gains a downward part.
  const Eigen::Quaterniond r = ave::world::camera::rotation_from_people_angles({0, 0, 30}, 0.0);
  const Eigen::Vector3d right = r * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(right.z(), -std::sin(30 * deg), 1e-12);
}

TEST(PeopleAngles, RoundTrip) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> yaw(0, 360), pitch(-85, 85), roll(-170, 170), gamma(-3, 3);
  for (int i = 0; i < 500; ++i) {
    const PeopleAngles a{yaw(rng), pitch(rng), roll(rng)};
    const double g = gamma(rng) * deg;
    const auto b = ave::world::camera::people_angles_from_rotation(ave::world::camera::rotation_from_people_angles(a, g), g);
    EXPECT_NEAR(std::remainder(b.yaw_deg - a.yaw_deg, 360.0), 0.0, 1e-8);
    EXPECT_NEAR(b.pitch_deg, a.pitch_deg, 1e-8);
    EXPECT_NEAR(std::remainder(b.roll_deg - a.roll_deg, 360.0), 0.0, 1e-8);
  }
}

TEST(PeopleAngles, WorldFrameConvergenceIsApplied) {
  // Far east in zone 32 the convergence is a few degrees: yaw 0 must look at true north, which
  // is anticlockwise of grid north there.
  const ave::base::geo::WorldFrame w(ave::base::geo::Geodetic{60.0, 11.9});
  const ave::base::geo::Geodetic p{60.0, 11.9};
  const double g = w.grid_convergence_rad(p);
  EXPECT_GT(std::abs(g), 1.0 * deg);
  const auto q = ave::world::camera::rotation_from_people_angles({0, 0, 0}, g);
  const auto axis = ave::world::camera::optical_axis_direction({q, Eigen::Vector3d::Zero()});
  EXPECT_NEAR(std::remainder(axis.azimuth_grid_deg + g / deg, 360.0), 0.0, 1e-9);
}

TEST(CameraPose, TransformsAreInverse) {
  CameraPose pose{ave::world::camera::rotation_from_people_angles({40, -10, 5}, 0.01), Eigen::Vector3d(10, -20, 35)};
  const Eigen::Vector3d p(3, 4, 5);
  EXPECT_NEAR((pose.to_world(pose.to_camera(p)) - p).norm(), 0.0, 1e-12);
  EXPECT_NEAR(pose.to_camera(pose.p_W_m).norm(), 0.0, 1e-12);
}

} // namespace
