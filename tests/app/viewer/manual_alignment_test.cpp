// Manual alignment: editing a frame's pose and saving puts a 'manual' pose in the store that
// load_posed_frame (and the viewer's store source) then returns.
#include "ave/base/core/error.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ingest/store/store.hpp"
#include "ave/app/viewer/manual_alignment.hpp"
#include "viewer_fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace {

using namespace ave::app::viewer::test;

TEST(ManualAlignment, EditsFollowPeoplesAnglesAndFieldOfView) {
  const ave::world::model::WorldModel world = make_test_world();
  ave::app::scene::PosedFrame f;
  f.frame_id = 7;
  f.intrinsics = ave::world::camera::CameraIntrinsics::from_hfov(400, 300, 50.0);
  f.intrinsics.k1 = -0.05;
  f.pose.p_W_m = Eigen::Vector3d(10, 20, 1.5);
  const ave::base::geo::WorldFrame wf(ave::base::geo::Geodetic{world.anchor.lat_deg, world.anchor.lon_deg});
  const double gamma = wf.grid_convergence_rad(wf.to_geodetic(f.pose.p_W_m.head<2>()));
  f.pose.q_W_C = ave::world::camera::rotation_from_people_angles({30.0, 0.0, 0.0}, gamma);
  f.pose_partial = true;
  ave::app::viewer::ManualAlignment a(world, f);
  EXPECT_NEAR(a.initial().angles.yaw_deg, 30.0, 1e-9);
  EXPECT_NEAR(a.initial().hfov_deg, 50.0, 1e-9);
  EXPECT_FALSE(a.changed());
  EXPECT_EQ(a.pose().q_W_C.coeffs(), f.pose.q_W_C.coeffs());  // untouched: bit for bit
  a.edit().east_m = 2.0;
  a.edit().up_m = -0.5;
  a.edit().angles = {75.0, 10.0, -3.0};
  a.edit().hfov_deg = 70.0;
  EXPECT_TRUE(a.changed());
  const ave::world::camera::CameraPose p = a.pose();
  EXPECT_NEAR((p.p_W_m - Eigen::Vector3d(12, 20, 1.0)).norm(), 0.0, 1e-12);
  const auto back = ave::world::camera::people_angles_from_rotation(p.q_W_C, gamma);
  EXPECT_NEAR(back.yaw_deg, 75.0, 1e-9);
  EXPECT_NEAR(back.pitch_deg, 10.0, 1e-9);
  EXPECT_NEAR(back.roll_deg, -3.0, 1e-9);
  const ave::world::camera::CameraIntrinsics k = a.intrinsics();
  EXPECT_NEAR(k.hfov_deg(), 70.0, 1e-9);
  EXPECT_EQ(k.width_px, 400);
  EXPECT_DOUBLE_EQ(k.cx_px, f.intrinsics.cx_px);
  EXPECT_DOUBLE_EQ(k.k1, -0.05);
  EXPECT_NEAR(k.fy_px / k.fx_px, f.intrinsics.fy_px / f.intrinsics.fx_px, 1e-12);
  const ave::app::scene::PosedFrame e = a.edited_frame();
  EXPECT_EQ(e.pose_kind, ave::app::scene::PoseKind::manual);
  EXPECT_FALSE(e.pose_partial);
  a.reset();
  EXPECT_FALSE(a.changed());
  a.edit().hfov_deg = 200;
  EXPECT_THROW(a.intrinsics(), std::invalid_argument);
}

TEST(ManualAlignment, SavedPoseIsTheFramesManualPose) {
  ave::test::ScratchDir scratch;
  const ave::world::model::WorldModel world = make_test_world();
  const auto db = scratch / "ave.db";
  const auto ids = make_store(db, scratch.path(), world, {{Eigen::Vector2d(-70, -70), 45.0}});
  std::optional<ave::app::scene::PosedFrame> before;
  {
    const ave::ingest::store::Store s = ave::ingest::store::Store::open(db, {ave::ingest::store::OpenMode::read_only});
    before = ave::app::scene::load_posed_frame(s, world, ids[0]);
  }
  ASSERT_TRUE(before);
  EXPECT_TRUE(before->pose_partial);  // EXIF position and compass, no tilt
  EXPECT_NE(before->pose_kind, ave::app::scene::PoseKind::manual);

  // The operator raises the camera, turns it and tilts it down.
  ave::app::viewer::ManualAlignment a(world, *before);
  a.edit().north_m = 3.0;
  a.edit().up_m = 4.0;
  a.edit().angles.yaw_deg += 12.5;
  a.edit().angles.pitch_deg = -8.0;
  a.edit().angles.roll_deg = 1.5;
  a.edit().hfov_deg = a.initial().hfov_deg * 0.8;  // the photo was zoomed
  const ave::world::camera::CameraPose edited = a.pose();
  const std::int64_t pose_id = ave::app::viewer::save_manual_alignment(db, world, "town", ids[0], edited, a.intrinsics());
  EXPECT_GT(pose_id, 0);

  const ave::ingest::store::Store s = ave::ingest::store::Store::open(db, {ave::ingest::store::OpenMode::read_only});
  const auto after = ave::app::scene::load_posed_frame(s, world, ids[0]);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->pose_kind, ave::app::scene::PoseKind::manual);
  EXPECT_FALSE(after->pose_partial);
  EXPECT_NEAR((after->pose.p_W_m - edited.p_W_m).norm(), 0.0, 1e-9);
  EXPECT_NEAR(after->pose.q_W_C.angularDistance(edited.q_W_C), 0.0, 1e-9);
  EXPECT_NEAR((after->pose.p_W_m - before->pose.p_W_m - Eigen::Vector3d(0, 3, 4)).norm(), 0.0, 1e-9);
  // The field of view the operator chose comes back with the pose.
  EXPECT_NEAR(after->intrinsics.hfov_deg(), a.initial().hfov_deg * 0.8, 1e-9);
  EXPECT_NEAR(after->intrinsics.fx_px, a.intrinsics().fx_px, 1e-9);
  EXPECT_EQ(after->intrinsics.width_px, before->intrinsics.width_px);
  // The store has the row, source manual, in a world record of that name.
  const auto poses = s.poses_of_frame(ids[0]);
  ASSERT_FALSE(poses.empty());
  bool found = false;
  for (const auto& p : poses) found |= p.id == pose_id && p.source == ave::ingest::store::PoseSource::manual;
  EXPECT_TRUE(found);
  // The viewer's store source reports the manual pose.
  ave::app::scene::StoreFrameSource source(db, world);
  bool seen = false;
  for (const auto& f : source.poll())
    if (f.frame_id == ids[0]) {
      seen = true;
      EXPECT_EQ(f.pose_kind, ave::app::scene::PoseKind::manual);
      EXPECT_NEAR((f.pose.p_W_m - edited.p_W_m).norm(), 0.0, 1e-9);
    }
  EXPECT_TRUE(seen);
  // Saving a frame that does not exist names the database.
  EXPECT_THROW(ave::app::viewer::save_manual_alignment(db, world, "town", 9999, edited), ave::base::core::InputError);
}

} // namespace
