// Wall display rectangles and the tour: GL-free.
#include "ave/base/core/error.hpp"
#include "ave/app/viewer/camera_controller.hpp"
#include "ave/app/viewer/key_bindings.hpp"
#include "ave/app/viewer/tour.hpp"
#include "ave/app/viewer/wall_layout.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>
#include <vector>

namespace {

using ave::app::viewer::MonitorRect;

TEST(WallLayout, SpanIsTheUnionOfTheMonitors) {
  // Three monitors side by side, the middle one taller and the left one at negative x.
  const std::vector<MonitorRect> m{{-1920, 120, 1920, 1080}, {0, 0, 2560, 1440}, {2560, 200, 1920, 1080}};
  const auto r = ave::app::viewer::span_rectangle(m);
  ASSERT_TRUE(r);
  EXPECT_EQ(*r, (MonitorRect{-1920, 0, 1920 + 2560 + 1920, 1440}));
  // A 2x2 grid.
  const std::vector<MonitorRect> grid{{0, 0, 1920, 1080}, {1920, 0, 1920, 1080}, {0, 1080, 1920, 1080}, {1920, 1080, 1920, 1080}};
  EXPECT_EQ(*ave::app::viewer::span_rectangle(grid), (MonitorRect{0, 0, 3840, 2160}));
  // One monitor: itself; none: nothing; zero-sized ones are ignored.
  EXPECT_EQ(*ave::app::viewer::span_rectangle(std::vector<MonitorRect>{{100, 50, 800, 600}}), (MonitorRect{100, 50, 800, 600}));
  EXPECT_FALSE(ave::app::viewer::span_rectangle(std::vector<MonitorRect>{}));
  EXPECT_EQ(*ave::app::viewer::span_rectangle(std::vector<MonitorRect>{{5000, 5000, 0, 0}, {10, 20, 30, 40}}),
            (MonitorRect{10, 20, 30, 40}));
  EXPECT_EQ(ave::app::viewer::to_string(MonitorRect{-1920, 0, 6400, 1440}), "6400x1440-1920+0");
}

TEST(WallLayout, WallRectangleChoosesAMonitorOrTheSpan) {
  const std::vector<MonitorRect> m{{0, 0, 1920, 1080}, {1920, 0, 1280, 1024}};
  EXPECT_EQ(ave::app::viewer::wall_rectangle(m, false, 1), m[1]);
  EXPECT_EQ(ave::app::viewer::wall_rectangle(m, true, 0), (MonitorRect{0, 0, 3200, 1080}));
  EXPECT_THROW(ave::app::viewer::wall_rectangle(m, false, 2), ave::base::core::InputError);
  EXPECT_THROW(ave::app::viewer::wall_rectangle(m, false, -1), ave::base::core::InputError);
  EXPECT_THROW(ave::app::viewer::wall_rectangle(std::vector<MonitorRect>{}, true, 0), ave::base::core::InputError);
}

TEST(KeyBindings, AKioskQuitsOnCtrlQOnly) {
  using ave::app::viewer::KeyAction;
  namespace k = ave::app::viewer::keys;
  // Every key, with and without modifiers: in a kiosk nothing but Ctrl+Q does anything.
  for (int key = 32; key <= 348; ++key)
    for (const int mods : {0, 0x1, 0x4, 0x8}) EXPECT_EQ(ave::app::viewer::key_action(key, mods, true, false), KeyAction::none) << key;
  EXPECT_EQ(ave::app::viewer::key_action(k::q, k::mod_control, true, false), KeyAction::quit);
  EXPECT_EQ(ave::app::viewer::key_action(k::q, k::mod_control | 0x1, true, true), KeyAction::quit);
  // Not a kiosk: Escape quits, the bindings work, a plain Q (fly down) does not quit.
  EXPECT_EQ(ave::app::viewer::key_action(k::escape, 0, false, false), KeyAction::quit);
  EXPECT_EQ(ave::app::viewer::key_action(k::q, 0, false, false), KeyAction::none);
  EXPECT_EQ(ave::app::viewer::key_action(k::f, 0, false, false), KeyAction::fit);
  EXPECT_EQ(ave::app::viewer::key_action(k::n, 0, false, false), KeyAction::next_camera);
  EXPECT_EQ(ave::app::viewer::key_action(k::p, 0, false, false), KeyAction::previous_camera);
  EXPECT_EQ(ave::app::viewer::key_action(k::space, 0, false, false), KeyAction::play_pause);
  // While the operator types into a panel, keys are the panel's.
  EXPECT_EQ(ave::app::viewer::key_action(k::escape, 0, false, true), KeyAction::none);
  EXPECT_EQ(ave::app::viewer::key_action(k::f, 0, false, true), KeyAction::none);
}

std::vector<ave::app::viewer::TourViewpoint> some_viewpoints() {
  std::vector<ave::app::viewer::TourViewpoint> v;
  for (int i = 0; i < 3; ++i) {
    ave::app::viewer::TourViewpoint p;
    p.frame_id = 10 + i;
    p.pose.p_W_m = Eigen::Vector3d(-50.0 + 40.0 * i, -60.0 + 10.0 * i, 1.7);
    p.pose.q_W_C = ave::app::viewer::look_rotation(Eigen::Vector3d(0.2 * i, 1.0, 0.05));
    p.hfov_deg = 50.0 + 5.0 * i;
    v.push_back(p);
  }
  return v;
}

const Eigen::AlignedBox3d area(Eigen::Vector3d(-100, -100, 0), Eigen::Vector3d(100, 100, 40));

double pose_distance(const ave::world::camera::CameraPose& a, const ave::world::camera::CameraPose& b) {
  return (a.p_W_m - b.p_W_m).norm() + a.q_W_C.angularDistance(b.q_W_C);
}

TEST(Tour, DeterministicGivenTheTime) {
  const ave::app::viewer::Tour a(some_viewpoints(), area), b(some_viewpoints(), area);
  EXPECT_DOUBLE_EQ(a.period_s(), 3 * (4.0 + 8.0) + 4.0 + 40.0);
  for (double t = -13.7; t < 3 * a.period_s(); t += 0.37) {
    const auto va = a.at(t), vb = b.at(t);
    EXPECT_EQ(va.pose.p_W_m, vb.pose.p_W_m) << t;
    EXPECT_EQ(va.pose.q_W_C.coeffs(), vb.pose.q_W_C.coeffs()) << t;
    EXPECT_EQ(va.at_frame_id, vb.at_frame_id);
    // Periodic.
    const auto vp = a.at(t + a.period_s());
    EXPECT_LT(pose_distance(va.pose, vp.pose), 1e-6) << t;
  }
}

TEST(Tour, DwellsExactlyAtEachViewpointAndOrbitsTheArea) {
  const auto vps = some_viewpoints();
  const ave::app::viewer::Tour tour(vps, area);
  for (std::size_t i = 0; i < vps.size(); ++i) {
    const double t = static_cast<double>(i) * 12.0 + 4.0 + 3.0;  // inside the dwell
    const auto v = tour.at(t);
    ASSERT_TRUE(v.at_frame_id);
    EXPECT_EQ(*v.at_frame_id, vps[i].frame_id);
    EXPECT_EQ(v.pose.p_W_m, vps[i].pose.p_W_m);
    EXPECT_DOUBLE_EQ(v.hfov_deg, vps[i].hfov_deg);
  }
  // During the orbit: the area's centre is in front and every corner in view, at a constant distance.
  double distance = -1;
  for (double t = 3 * 12.0 + 4.0; t < tour.period_s(); t += 2.5) {
    const auto v = tour.at(t);
    EXPECT_FALSE(v.at_frame_id);
    const Eigen::Vector3d to_centre = area.center() - v.pose.p_W_m;
    if (distance < 0) distance = to_centre.norm();
    EXPECT_NEAR(to_centre.norm(), distance, 1e-6);
    EXPECT_NEAR((v.pose.optical_axis_W() - to_centre.normalized()).norm(), 0.0, 1e-9);
    const auto k = ave::world::camera::CameraIntrinsics::from_hfov(1600, 900, v.hfov_deg);
    for (int c = 0; c < 8; ++c) {
      const auto px = k.project(v.pose.to_camera(area.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c))));
      ASSERT_TRUE(px);
      EXPECT_TRUE(px->x() >= 0 && px->x() <= 1600 && px->y() >= 0 && px->y() <= 900) << t;
    }
  }
}

TEST(Tour, MovesSmoothly) {
  const ave::app::viewer::Tour tour(some_viewpoints(), area);
  // No jumps anywhere in the cycle: halving the time step halves the largest step in pose (a
  // jump would keep it the same size).
  const auto largest_step = [&](double dt) {
    double worst = 0;
    for (double t = 0; t < tour.period_s() + 1.0; t += 0.005) worst = std::max(worst, pose_distance(tour.at(t).pose, tour.at(t + dt).pose));
    return worst;
  };
  const double s1 = largest_step(0.02), s2 = largest_step(0.01);
  EXPECT_GT(s1, 0.0);
  EXPECT_LT(s2, 0.6 * s1);
  // Without viewpoints it is an orbit only.
  const ave::app::viewer::Tour orbit_only({}, area);
  EXPECT_DOUBLE_EQ(orbit_only.period_s(), 44.0);
  EXPECT_FALSE(orbit_only.at(10.0).viewpoint_index);
  EXPECT_THROW(ave::app::viewer::Tour({}, Eigen::AlignedBox3d()), std::invalid_argument);
}

} // namespace
