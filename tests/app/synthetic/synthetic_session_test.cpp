#include "ave/app/synthetic/synthetic_session.hpp"
#include "ave/app/render/gl_context.hpp"
#include "ave/app/render/scene_renderer.hpp"
#include "ave/app/scene/store_frames.hpp"
#include "ingest/store/store.hpp"
#include "ave/world/synth/synth_town.hpp"
#include "ave/world/build/world_builder.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <optional>

namespace {

using namespace ave;

struct Town {
  test::ScratchDir dir;
  world::model::WorldModel world;
  Town() {
    const auto m = world::synth::write_synth_town(dir / "town");
    world::build::WorldBuildOptions o;
    o.osm_file = m.osm_file;
    o.dem_file = m.dem_file;
    world = world::build::build_world(o).world;
  }
};

std::optional<app::render::OffscreenContext> context_or_skip() {
  try {
    return app::render::OffscreenContext::create();
  } catch (const app::render::RenderError& e) {
    return std::nullopt;
  }
}

TEST(SyntheticSession, StoresPosedPhotosWhosePosesMatchTheTruth) {
  auto ctx = context_or_skip();
  if (!ctx) GTEST_SKIP() << "no OpenGL context (EGL device or surfaceless) on this machine";
  Town town;
  app::render::SceneRenderer facades(town.world);
  auto store = ingest::store::Store::open(town.dir / "ave.db");
  app::synthetic::SyntheticSessionOptions o;
  o.duration_s = 27.0;
  o.convergence_s = 15.0;
  o.photo_interval_s = 3.0;
  o.photo_width_px = 240;
  o.photo_height_px = 320;
  const auto r = app::synthetic::write_synthetic_session(store, town.world, facades, o);
  // Photos at 15, 18, 21, 24 s and, when a frame falls at or after it before the end, 27 s.
  EXPECT_GE(r.photos, 4u);
  EXPECT_LE(r.photos, 5u);
  // The closed-loop bounds of the fusion tests for a standing, panning phone with GNSS
  // (tests/fusion/closed_loop): horizontal RMS within 4 m, attitude within ~3°.
  EXPECT_LT(r.rms_position_error_m, 6.0);
  EXPECT_LT(r.rms_rotation_error_deg, 4.0);
  EXPECT_GT(r.rms_position_error_m, 0.0);  // the estimator's pose, not the truth, is what is stored

  const auto frames = store.frames_of_session(r.session_id);
  ASSERT_EQ(frames.size(), r.photos);
  for (const auto& f : frames) {
    ASSERT_TRUE(f.image_sha256);
    EXPECT_TRUE(std::filesystem::exists(store.image_path(*f.image_sha256, f.image_ext)));
    EXPECT_EQ(f.source, ingest::store::FrameSource::synthetic);
    ASSERT_TRUE(f.meta.contains("truth"));
    const auto poses = store.poses_of_frame(f.id);
    ASSERT_EQ(poses.size(), 1u);
    EXPECT_EQ(poses[0].source, ingest::store::PoseSource::ekf);
    ASSERT_TRUE(poses[0].covariance);
    const Eigen::Vector3d truth(f.meta["truth"]["p_W_m"][0].get<double>(), f.meta["truth"]["p_W_m"][1].get<double>(),
                                f.meta["truth"]["p_W_m"][2].get<double>());
    const Eigen::Vector3d est(poses[0].p_W_m[0], poses[0].p_W_m[1], poses[0].p_W_m[2]);
    EXPECT_LT((truth - est).norm(), 10.0);
    // The camera stands on the ground: 1-2 m above the start point's terrain.
    EXPECT_GT(truth.z() - r.start_W_m.z(), 0.8);
    EXPECT_LT(truth.z() - r.start_W_m.z(), 2.5);
  }
  // The viewer's source sees them, posed by the EKF.
  app::scene::StoreFrameSource source(store.database_path(), town.world);
  const auto posed = source.poll();
  ASSERT_EQ(posed.size(), r.photos);
  EXPECT_EQ(posed[0].pose_kind, app::scene::PoseKind::ekf);
  EXPECT_EQ(posed[0].intrinsics.width_px, 240);
  EXPECT_FALSE(posed[0].pose_partial);
}

TEST(SyntheticSession, IsDeterministic) {
  auto ctx = context_or_skip();
  if (!ctx) GTEST_SKIP() << "no OpenGL context (EGL device or surfaceless) on this machine";
  Town town;
  app::render::SceneRenderer facades(town.world);
  app::synthetic::SyntheticSessionOptions o;
  o.duration_s = 21.0;
  o.photo_width_px = 120;
  o.photo_height_px = 160;
  auto a = ingest::store::Store::open(town.dir / "a.db");
  auto b = ingest::store::Store::open(town.dir / "b.db");
  const auto ra = app::synthetic::write_synthetic_session(a, town.world, facades, o);
  const auto rb = app::synthetic::write_synthetic_session(b, town.world, facades, o);
  EXPECT_EQ(a.frame_image_hashes(), b.frame_image_hashes());
  ASSERT_EQ(ra.photos, rb.photos);
  const auto fa = a.frames_of_session(ra.session_id), fb = b.frames_of_session(rb.session_id);
  for (std::size_t i = 0; i < fa.size(); ++i) {
    const auto pa = a.poses_of_frame(fa[i].id), pb = b.poses_of_frame(fb[i].id);
    ASSERT_EQ(pa.size(), 1u);
    EXPECT_EQ(pa[0].p_W_m, pb[0].p_W_m);
    EXPECT_EQ(pa[0].q_W_C, pb[0].q_W_C);
  }
}

TEST(SyntheticSession, RejectsBadOptions) {
  auto ctx = context_or_skip();
  if (!ctx) GTEST_SKIP() << "no OpenGL context (EGL device or surfaceless) on this machine";
  Town town;
  app::render::SceneRenderer facades(town.world);
  auto store = ingest::store::Store::open(town.dir / "ave.db");
  app::synthetic::SyntheticSessionOptions o;
  o.photo_interval_s = 0;
  EXPECT_THROW(app::synthetic::write_synthetic_session(store, town.world, facades, o), std::invalid_argument);
  o = {};
  o.convergence_s = o.duration_s;
  EXPECT_THROW(app::synthetic::write_synthetic_session(store, town.world, facades, o), std::invalid_argument);
  EXPECT_TRUE(store.frame_image_hashes().empty());
}

} // namespace
