#include "ave/base/core/error.hpp"
#include "ave/base/geo/world_frame.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ingest/store/store.hpp"
#include "ingest/store/world_records.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <numbers>

namespace {

using namespace ave;
constexpr double deg = std::numbers::pi / 180.0;

world::model::WorldModel monaco_world() {
  world::model::WorldModel w;
  w.anchor.lat_deg = 43.7384;
  w.anchor.lon_deg = 7.4246;
  w.anchor.utm_zone = 32;
  w.anchor.northern_hemisphere = true;
  return w;
}

struct Fixture {
  test::ScratchDir dir;
  ingest::store::Store store = ingest::store::Store::open(dir / "ave.db");
  std::int64_t session = 0;

  Fixture() {
    ingest::store::Transaction tx(store);
    ingest::store::SessionRecord s;
    s.kind = ingest::store::SessionKind::photo_ingest;
    s.started_utc_ns = 1;
    session = store.add_session(s);
    tx.commit();
  }

  std::int64_t add_frame(std::int64_t utc_ns, bool with_intrinsics = true) {
    ingest::store::Transaction tx(store);
    ingest::store::FrameRecord f;
    f.session_id = session;
    f.utc_ns = utc_ns;
    f.source_path = "/photos/p" + std::to_string(utc_ns) + ".jpg";
    f.width_px = 4000;
    f.height_px = 3000;
    if (with_intrinsics) f.intrinsics = ingest::store::FrameIntrinsics{3000, 3000, 2000, 1500, "test"};
    const auto id = store.add_frame(f).frame_id;
    tx.commit();
    return id;
  }

  void add_geo(std::int64_t frame, double lat, double lon, std::optional<double> heading, bool true_north,
               std::optional<double> pitch = std::nullopt) {
    ingest::store::Transaction tx(store);
    ingest::store::GeoPoseRecord g;
    g.frame_id = frame;
    g.lat_deg = lat;
    g.lon_deg = lon;
    g.h_msl_m = 55.0;
    g.heading_deg = heading;
    if (heading) g.heading_true_north = true_north;
    g.pitch_deg = pitch;
    g.roll_deg = pitch ? std::optional<double>(0.0) : std::nullopt;
    store.add_geo_pose(g);
    tx.commit();
  }
};

TEST(StoreFrames, EnsureWorldRecordIsIdempotentAndRejectsAnotherAnchor) {
  Fixture fx;
  const auto w = monaco_world();
  const auto id = ingest::store::ensure_world_record(fx.store, w.anchor, "monaco");
  EXPECT_EQ(ingest::store::ensure_world_record(fx.store, w.anchor, "monaco"), id);
  auto other = w;
  other.anchor.lat_deg += 0.01;
  EXPECT_THROW(ingest::store::ensure_world_record(fx.store, other.anchor, "monaco"), base::core::InputError);
  EXPECT_NE(ingest::store::ensure_world_record(fx.store, other.anchor, "monaco-2"), id);
}

TEST(StoreFrames, GeoPoseGivesPartialPoseWithTrueHeading) {
  Fixture fx;
  const auto w = monaco_world();
  const auto frame = fx.add_frame(1'700'000'000'000'000'000);
  fx.add_geo(frame, 43.7390, 7.4250, 90.0, true);
  const auto posed = app::scene::load_posed_frame(fx.store, w, frame);
  ASSERT_TRUE(posed);
  EXPECT_TRUE(posed->pose_partial);
  EXPECT_EQ(posed->pose_kind, app::scene::PoseKind::exif);
  EXPECT_EQ(posed->label, "p1700000000000000000.jpg");
  const base::geo::WorldFrame wf(base::geo::Geodetic{w.anchor.lat_deg, w.anchor.lon_deg}, base::geo::UtmZone{32, true});
  const auto xy = wf.to_local_m({43.7390, 7.4250});
  EXPECT_NEAR((posed->pose.p_W_m - Eigen::Vector3d(xy.x(), xy.y(), 55.0)).norm(), 0.0, 1e-9);
  const auto axis = world::camera::optical_axis_direction(posed->pose);
  // Grid azimuth = true azimuth - convergence.
  EXPECT_NEAR(axis.azimuth_grid_deg, 90.0 - wf.grid_convergence_rad({43.7390, 7.4250}) / deg, 1e-9);
  EXPECT_NEAR(posed->intrinsics.fx_px, 3000.0, 0.0);
  EXPECT_EQ(posed->intrinsics.width_px, 4000);
}

TEST(StoreFrames, MagneticHeadingIsTurnedToTrueNorth) {
  Fixture fx;
  const auto w = monaco_world();
  const auto a = fx.add_frame(1'750'000'000'000'000'000);
  fx.add_geo(a, 43.7390, 7.4250, 90.0, false, 5.0);
  const auto posed = app::scene::load_posed_frame(fx.store, w, a);
  ASSERT_TRUE(posed);
  const base::geo::WorldFrame wf(base::geo::Geodetic{w.anchor.lat_deg, w.anchor.lon_deg}, base::geo::UtmZone{32, true});
  const auto angles = world::camera::people_angles_from_rotation(posed->pose.q_W_C, wf.grid_convergence_rad({43.7390, 7.4250}));
  // WMM2025 declination at Monaco in 2025 is about +2.6° (east).
  EXPECT_GT(angles.yaw_deg - 90.0, 1.5);
  EXPECT_LT(angles.yaw_deg - 90.0, 4.0);
  EXPECT_NEAR(angles.pitch_deg, 5.0, 1e-9);
}

TEST(StoreFrames, ManualBeatsEkfBeatsExifAndSourceSeesNewPoses) {
  Fixture fx;
  const auto w = monaco_world();
  const auto world_id = ingest::store::ensure_world_record(fx.store, w.anchor, "monaco");
  const auto f1 = fx.add_frame(2000);
  const auto f2 = fx.add_frame(1000);
  const auto f3 = fx.add_frame(3000, false);  // no intrinsics: never posed
  fx.add_geo(f1, 43.7390, 7.4250, 10.0, true);
  fx.add_geo(f2, 43.7391, 7.4251, 20.0, true);
  fx.add_geo(f3, 43.7391, 7.4251, 20.0, true);
  {
    ingest::store::Transaction tx(fx.store);
    ingest::store::PoseRecord p;
    p.world_id = world_id;
    p.frame_id = f1;
    p.source = ingest::store::PoseSource::ekf;
    p.p_W_m = {1, 2, 3};
    fx.store.add_pose(p);
    tx.commit();
  }
  app::scene::StoreFrameSource source(fx.store.database_path(), w);
  auto first = source.poll();
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].frame_id, f2);  // time order
  EXPECT_EQ(first[1].frame_id, f1);
  EXPECT_EQ(first[1].pose_kind, app::scene::PoseKind::ekf);
  EXPECT_FALSE(first[1].pose_partial);
  EXPECT_EQ(source.frames_without_pose(), 1u);
  EXPECT_TRUE(source.poll().empty());

  world::camera::CameraPose manual;
  manual.p_W_m = Eigen::Vector3d(7, 8, 9);
  manual.q_W_C = world::camera::rotation_from_people_angles({45, 10, -3}, 0.0);
  app::scene::save_manual_pose(fx.store, world_id, f1, manual);
  const auto second = source.poll();
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].frame_id, f1);
  EXPECT_EQ(second[0].pose_kind, app::scene::PoseKind::manual);
  EXPECT_NEAR((second[0].pose.p_W_m - manual.p_W_m).norm(), 0.0, 1e-12);
  EXPECT_NEAR(second[0].pose.q_W_C.angularDistance(manual.q_W_C), 0.0, 1e-9);

  const auto f4 = fx.add_frame(500);
  fx.add_geo(f4, 43.7392, 7.4252, std::nullopt, true);
  const auto third = source.poll();
  ASSERT_EQ(third.size(), 1u);
  EXPECT_EQ(third[0].frame_id, f4);
  EXPECT_TRUE(third[0].pose_partial);
}

TEST(StoreFrames, ManualPoseKeepsTheIntrinsicsItWasAlignedWith) {
  Fixture fx;
  const auto w = monaco_world();
  const auto world_id = ingest::store::ensure_world_record(fx.store, w.anchor, "monaco");
  const auto f = fx.add_frame(1000);
  fx.add_geo(f, 43.7390, 7.4250, 10.0, true);
  auto zoomed = world::camera::CameraIntrinsics::from_hfov(4000, 3000, 40.0);
  world::camera::CameraPose pose;
  app::scene::save_manual_pose(fx.store, world_id, f, pose, zoomed);
  const auto posed = app::scene::load_posed_frame(fx.store, w, f);
  ASSERT_TRUE(posed);
  EXPECT_NEAR(posed->intrinsics.hfov_deg(), 40.0, 1e-9);
  // Without intrinsics a later manual pose falls back to the frame's own (fx 3000).
  app::scene::save_manual_pose(fx.store, world_id, f, pose);
  EXPECT_DOUBLE_EQ(app::scene::load_posed_frame(fx.store, w, f)->intrinsics.fx_px, 3000.0);
  auto wrong_size = world::camera::CameraIntrinsics::from_hfov(400, 300, 40.0);
  EXPECT_THROW(app::scene::save_manual_pose(fx.store, world_id, f, pose, wrong_size), std::invalid_argument);
}

TEST(StoreFrames, PosesOfAnotherWorldAreIgnored) {
  Fixture fx;
  const auto w = monaco_world();
  auto elsewhere = w;
  elsewhere.anchor.lat_deg = 52.5;
  elsewhere.anchor.lon_deg = 13.4;
  elsewhere.anchor.utm_zone = 33;
  const auto other_id = ingest::store::ensure_world_record(fx.store, elsewhere.anchor, "berlin");
  const auto f = fx.add_frame(1000);
  {
    ingest::store::Transaction tx(fx.store);
    ingest::store::PoseRecord p;
    p.world_id = other_id;
    p.frame_id = f;
    p.source = ingest::store::PoseSource::manual;
    fx.store.add_pose(p);
    tx.commit();
  }
  EXPECT_FALSE(app::scene::load_posed_frame(fx.store, w, f));  // no geo pose, and the pose is Berlin's
  EXPECT_TRUE(app::scene::load_posed_frame(fx.store, elsewhere, f));
  EXPECT_THROW(app::scene::load_posed_frame(fx.store, w, 999), base::core::InputError);
}

} // namespace
