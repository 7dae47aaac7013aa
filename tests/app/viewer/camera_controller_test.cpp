// The viewer's GL-free camera controller: orbit, fly, fit, jump.
#include "ave/app/viewer/camera_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace {

using ave::app::viewer::CameraController;
constexpr double deg = std::numbers::pi / 180.0;

// Image x right, y down, z forward: the rotation must be proper and orthonormal.
void expect_proper_rotation(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  EXPECT_NEAR((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-9);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
}

TEST(CameraController, LookRotationIsLevelAndLooksAlongTheDirection) {
  const Eigen::Vector3d f = Eigen::Vector3d(1.0, 2.0, -0.5).normalized();
  const Eigen::Quaterniond q = ave::app::viewer::look_rotation(f);
  expect_proper_rotation(q);
  EXPECT_NEAR(((q * Eigen::Vector3d::UnitZ()) - f).norm(), 0.0, 1e-12);
  // Level: the image x axis is horizontal, image y (down) points below the horizon.
  EXPECT_NEAR((q * Eigen::Vector3d::UnitX()).z(), 0.0, 1e-12);
  EXPECT_LT((q * Eigen::Vector3d::UnitY()).z(), 0.0);
  // Looking north, image x is east.
  const Eigen::Quaterniond qn = ave::app::viewer::look_rotation(Eigen::Vector3d::UnitY());
  EXPECT_NEAR(((qn * Eigen::Vector3d::UnitX()) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
}

TEST(CameraController, OrbitKeepsTargetAndDistance) {
  CameraController c;
  const Eigen::Vector3d target(12.0, -40.0, 7.0);
  c.set_orbit(target, 150.0, 10.0 * deg, -30.0 * deg);
  const Eigen::Vector3d eye0 = c.pose().p_W_m;
  for (int i = 0; i < 50; ++i) {
    c.orbit(7.0 * deg, (i % 2 == 0 ? 3.0 : -2.0) * deg);
    EXPECT_NEAR(c.distance_m(), 150.0, 1e-9);
    EXPECT_NEAR((c.target_W() - target).norm(), 0.0, 1e-12);
    // Still looking at the target.
    const Eigen::Vector3d to_target = (target - c.pose().p_W_m).normalized();
    EXPECT_NEAR((c.pose().optical_axis_W() - to_target).norm(), 0.0, 1e-9);
    expect_proper_rotation(c.pose().q_W_C);
  }
  EXPECT_GT((c.pose().p_W_m - eye0).norm(), 1.0);  // it did move
  // Elevation is limited: orbiting far up stops short of the zenith, the camera stays level.
  c.orbit(0.0, 200.0 * deg);
  EXPECT_NEAR(c.distance_m(), 150.0, 1e-9);
  EXPECT_LT(c.pose().optical_axis_W().z(), -std::sin(88.0 * deg));
  EXPECT_GT(c.pose().optical_axis_W().z(), -std::sin(89.5 * deg));
  EXPECT_NEAR((c.pose().q_W_C * Eigen::Vector3d::UnitX()).z(), 0.0, 1e-9);
}

TEST(CameraController, OrbitUpRaisesTheEye) {
  CameraController c;
  c.set_orbit(Eigen::Vector3d::Zero(), 100.0, 0.0, -20.0 * deg);
  const double z0 = c.pose().p_W_m.z();
  c.orbit(0.0, 10.0 * deg);
  EXPECT_GT(c.pose().p_W_m.z(), z0 + 1.0);
  // Azimuth clockwise seen from above: looking north, a positive turn moves the view east, so
  // the eye moves west (x decreases).
  const double x0 = c.pose().p_W_m.x();
  c.orbit(10.0 * deg, 0.0);
  EXPECT_LT(c.pose().p_W_m.x(), x0);
  EXPECT_GT(c.pose().optical_axis_W().x(), 0.0);
}

TEST(CameraController, ZoomAndPan) {
  CameraController c;
  c.set_orbit(Eigen::Vector3d(5, 5, 0), 100.0, 0.3, -0.4);
  const Eigen::Vector3d axis = c.pose().optical_axis_W();
  c.zoom(0.5);
  EXPECT_NEAR(c.distance_m(), 50.0, 1e-9);
  EXPECT_NEAR((c.pose().optical_axis_W() - axis).norm(), 0.0, 1e-12);
  c.zoom(1e-6);
  EXPECT_NEAR(c.distance_m(), 0.5, 1e-9);
  c.zoom(200.0);
  const Eigen::Vector3d t0 = c.target_W(), e0 = c.pose().p_W_m;
  c.pan(3.0, -2.0);
  const Eigen::Vector3d right = c.pose().q_W_C * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d up = c.pose().q_W_C * -Eigen::Vector3d::UnitY();
  EXPECT_NEAR(((c.target_W() - t0) - (3.0 * right - 2.0 * up)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(((c.pose().p_W_m - e0) - (c.target_W() - t0)).norm(), 0.0, 1e-9);
  EXPECT_THROW(c.zoom(0.0), std::invalid_argument);
}

TEST(CameraController, FlyMovesAlongTheView) {
  CameraController c;
  c.set_orbit(Eigen::Vector3d::Zero(), 80.0, 40.0 * deg, -25.0 * deg);
  const Eigen::Vector3d p0 = c.pose().p_W_m;
  const Eigen::Vector3d axis = c.pose().optical_axis_W();
  const Eigen::Vector3d right = c.pose().q_W_C * Eigen::Vector3d::UnitX();
  const Eigen::Quaterniond q0 = c.pose().q_W_C;
  c.fly(10.0, 0.0, 0.0);
  EXPECT_NEAR((c.pose().p_W_m - (p0 + 10.0 * axis)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(c.distance_m(), 80.0, 1e-9);  // the target travels with the eye
  c.fly(0.0, -4.0, 2.0);
  EXPECT_NEAR((c.pose().p_W_m - (p0 + 10.0 * axis - 4.0 * right + 2.0 * Eigen::Vector3d::UnitZ())).norm(), 0.0, 1e-9);
  EXPECT_NEAR(c.pose().q_W_C.angularDistance(q0), 0.0, 1e-12);  // flying never turns
  // Mouse look turns in place.
  const Eigen::Vector3d p1 = c.pose().p_W_m;
  c.look(15.0 * deg, 5.0 * deg);
  EXPECT_NEAR((c.pose().p_W_m - p1).norm(), 0.0, 1e-12);
  const Eigen::Vector3d a = c.pose().optical_axis_W();
  EXPECT_NEAR(std::atan2(a.x(), a.y()), 55.0 * deg, 1e-9);
  EXPECT_NEAR(std::asin(a.z()), -20.0 * deg, 1e-9);
  expect_proper_rotation(c.pose().q_W_C);
}

TEST(CameraController, FitContainsEveryCornerOfTheBounds) {
  const Eigen::AlignedBox3d boxes[] = {
      Eigen::AlignedBox3d(Eigen::Vector3d(-100, -80, 0), Eigen::Vector3d(120, 90, 45)),
      Eigen::AlignedBox3d(Eigen::Vector3d(1000, 2000, 50), Eigen::Vector3d(1010, 2400, 60)),  // long and thin
      Eigen::AlignedBox3d(Eigen::Vector3d(-5, -5, -5), Eigen::Vector3d(5, 5, 300)),           // a tower
  };
  for (const auto& box : boxes) {
    for (const double aspect : {16.0 / 9.0, 1.0, 0.5}) {
      for (const double az : {0.0, 30.0, 135.0, 270.0}) {
        CameraController c;
        c.fit(box, aspect, az * deg, -35.0 * deg);
        const int w = 1000, h = static_cast<int>(std::lround(1000 / aspect));
        const ave::app::render::ViewCamera cam = c.view_camera(w, h);
        int on_edge = 0;
        for (int i = 0; i < 8; ++i) {
          const Eigen::Vector3d corner = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i));
          const Eigen::Vector3d p_C = cam.pose.to_camera(corner);
          ASSERT_GT(p_C.z(), cam.near_m) << "corner behind the near plane";
          ASSERT_LT(p_C.z(), cam.far_m) << "corner beyond the far plane";
          const auto px = cam.intrinsics.project(p_C);
          ASSERT_TRUE(px);
          EXPECT_GE(px->x(), 0.0);
          EXPECT_LE(px->x(), w);
          EXPECT_GE(px->y(), 0.0);
          EXPECT_LE(px->y(), h);
          if (px->x() < 0.06 * w || px->x() > 0.94 * w || px->y() < 0.06 * h || px->y() > 0.94 * h) ++on_edge;
        }
        // Tight: some corner reaches the margin (the view is not needlessly far away).
        EXPECT_GT(on_edge, 0);
        // The box's centre is at the image centre.
        const auto centre = cam.intrinsics.project(cam.pose.to_camera(box.center()));
        ASSERT_TRUE(centre);
        EXPECT_NEAR(centre->x(), 0.5 * w, 1e-6);
        EXPECT_NEAR(centre->y(), 0.5 * h, 1e-6);
      }
    }
  }
}

TEST(CameraController, JumpReproducesThePoseAndThePhotoExactly) {
  ave::world::camera::CameraPose pose;
  pose.p_W_m = Eigen::Vector3d(31.25, -17.5, 1.6);
  pose.q_W_C = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, -0.9, 0.4).normalized())) *
               ave::app::viewer::look_rotation(Eigen::Vector3d(0.3, 1.0, 0.05));
  pose.q_W_C.normalize();
  ave::world::camera::CameraIntrinsics k = ave::world::camera::CameraIntrinsics::from_hfov(4000, 3000, 66.0);
  k.cx_px = 1990.0;
  k.cy_px = 1510.0;
  CameraController c;
  c.jump_to(pose, k);
  EXPECT_TRUE(c.locked_to_camera());
  EXPECT_EQ(c.pose().p_W_m, pose.p_W_m);
  EXPECT_EQ(c.pose().q_W_C.coeffs(), pose.q_W_C.coeffs());
  // In a wider viewport the photo is pillar-boxed: a world point lands where it lands in the
  // photo, scaled and offset by the photo's rectangle.
  const int w = 1280, h = 720;
  const auto cam = c.view_camera(w, h);
  EXPECT_EQ(cam.pose.p_W_m, pose.p_W_m);
  EXPECT_EQ(cam.pose.q_W_C.coeffs(), pose.q_W_C.coeffs());
  const auto rect = c.photo_rect(w, h);
  ASSERT_TRUE(rect);
  EXPECT_NEAR(rect->y0, 0.0, 1e-12);
  EXPECT_NEAR(rect->y1, 720.0, 1e-12);
  EXPECT_NEAR(rect->x1 - rect->x0, 960.0, 1e-9);
  const double s = 720.0 / 3000.0;
  for (const Eigen::Vector3d& p_W : {Eigen::Vector3d(40, 10, 5), Eigen::Vector3d(20, 30, -2), Eigen::Vector3d(60, 50, 20)}) {
    const auto in_photo = k.project(pose.to_camera(p_W));
    const auto in_view = cam.intrinsics.project(cam.pose.to_camera(p_W));
    ASSERT_TRUE(in_photo && in_view);
    EXPECT_NEAR(in_view->x(), rect->x0 + s * in_photo->x(), 1e-9);
    EXPECT_NEAR(in_view->y(), rect->y0 + s * in_photo->y(), 1e-9);
  }
  // Moving unlocks: the photo no longer lines up, the plain field of view returns.
  c.fly(1.0, 0.0, 0.0);
  EXPECT_FALSE(c.locked_to_camera());
  EXPECT_FALSE(c.photo_rect(w, h));
  EXPECT_NEAR(c.view_camera(w, h).intrinsics.hfov_deg(), 66.0, 1e-9);
}

TEST(CameraController, AreaOfInterestIsTheBuildingsElseTheTerrain) {
  ave::world::model::WorldModel w;
  EXPECT_TRUE(ave::app::viewer::area_of_interest(w).isEmpty());
  ave::world::model::Mesh terrain;
  terrain.positions_m = {Eigen::Vector3d(-500, -400, 0), Eigen::Vector3d(500, 400, 12)};
  w.terrain = terrain;
  auto box = ave::app::viewer::area_of_interest(w);
  EXPECT_EQ(box.min(), Eigen::Vector3d(-500, -400, 0));
  EXPECT_EQ(box.max(), Eigen::Vector3d(500, 400, 12));
  ave::world::model::BuiltBuilding b;
  ave::world::model::BuiltVolume v;
  v.mesh.positions_m = {Eigen::Vector3d(-20, 5, 1), Eigen::Vector3d(30, 40, 25)};
  b.volumes.push_back(v);
  v.mesh.positions_m = {Eigen::Vector3d(60, -10, 2)};
  b.volumes.push_back(v);
  w.buildings.push_back(b);
  box = ave::app::viewer::area_of_interest(w);
  EXPECT_EQ(box.min(), Eigen::Vector3d(-20, -10, 1));
  EXPECT_EQ(box.max(), Eigen::Vector3d(60, 40, 25));
}

} // namespace
