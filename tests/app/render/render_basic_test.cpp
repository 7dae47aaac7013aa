// Context creation, image I/O, OSM colours and lighting, linear depth, fit_view, input checks.
#include "render_test_support.hpp"

#include "ave/base/core/error.hpp"
#include "test_support.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>

namespace ave::app::render::test {
namespace {

using world::model::Rgb8;

TEST_F(RenderTest, ContextReportsRendererAndPlatform) {
  EXPECT_FALSE(context->renderer().empty());
  EXPECT_TRUE(context->platform() == "device" || context->platform() == "surfaceless") << context->platform();
  OffscreenContext moved = std::move(*context);
  moved.make_current();
  EXPECT_FALSE(moved.renderer().empty());
}

TEST(RenderImage, WriteReadRoundTripAndDownsample) {
  ave::test::ScratchDir dir;
  Rgba8Image img(40, 20);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 40; ++x) {
      std::uint8_t* p = img.pixel(x, y);
      p[0] = static_cast<std::uint8_t>(x * 6), p[1] = static_cast<std::uint8_t>(y * 12), p[2] = 77, p[3] = 255;
    }
  write_png(dir / "a.png", img);
  const Rgba8Image back = read_image(dir / "a.png");
  ASSERT_EQ(back.width_px, 40);
  ASSERT_EQ(back.height_px, 20);
  EXPECT_EQ(back.rgba, img.rgba);
  const Rgba8Image small = downsample_to(img, 10);
  EXPECT_EQ(small.width_px, 10);
  EXPECT_EQ(small.height_px, 5);
  // Area averaging: the 4x4 block at the top-left has mean red (0+6+12+18)/4 = 9.
  EXPECT_NEAR(small.pixel(0, 0)[0], 9, 1);
  EXPECT_EQ(downsample_to(img, 100).rgba, img.rgba);
}

TEST(RenderImage, BadInputNamesTheFile) {
  ave::test::ScratchDir dir;
  const auto missing = dir / "missing.jpg";
  try {
    read_image(missing);
    FAIL() << "no exception";
  } catch (const base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.jpg"), std::string::npos) << e.what();
  }
  const auto corrupt = dir / "corrupt.jpg";
  std::ofstream(corrupt) << "\xff\xd8\xff this is not a jpeg";
  try {
    read_image(corrupt);
    FAIL() << "no exception";
  } catch (const base::core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt.jpg"), std::string::npos) << e.what();
  }
  const auto unwritable = dir / "no_such_dir" / "x.png";
  try {
    write_png(unwritable, Rgba8Image(4, 4));
    FAIL() << "no exception";
  } catch (const base::core::OutputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.png"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(unwritable));
}

world::model::WorldModel coloured_world() {
  world::model::WorldModel w;
  w.buildings.push_back(box_building(1, -5, -5, 5, 5, 10, Rgb8{200, 30, 40}, Rgb8{20, 60, 210}));
  w.buildings.push_back(box_building(2, 20, -5, 30, 5, 10));  // untagged: defaults
  w.terrain = ground_mesh(60, 10);
  return w;
}

std::array<int, 3> rgb(const Rgba8Image& img, int x, int y) {
  const std::uint8_t* p = img.pixel(x, y);
  return {p[0], p[1], p[2]};
}

TEST_F(RenderTest, OsmColoursOnWallsRoofsAndTerrain) {
  SceneRenderer renderer(coloured_world());
  // From the south-west, above: sees the south wall, the roof and the ground in front.
  const ViewCamera cam = look_at({-2, -40, 25}, {0, 0, 5}, 320, 240, 60);
  DrawOptions opt;
  opt.lighting = false;
  const Rgba8Image img = renderer.render_image(cam, opt);
  auto find = [&](const Eigen::Vector3d& p_W) {
    const auto px = cam.intrinsics.project(cam.pose.to_camera(p_W));
    EXPECT_TRUE(px.has_value());
    const Eigen::Vector2i i(static_cast<int>(px->x()), static_cast<int>(px->y()));
    EXPECT_TRUE(i.x() >= 0 && i.y() >= 0 && i.x() < 320 && i.y() < 240) << i.transpose();
    return Eigen::Vector2i(std::clamp(i.x(), 0, 319), std::clamp(i.y(), 0, 239));
  };
  const Eigen::Vector2i wall = find({0, -5, 4}), roof = find({0, 0, 10}), ground = find({0, -12, 0});
  if (std::getenv("AVE_RENDER_DEBUG")) write_png("osm_colours_debug.png", img);
  EXPECT_EQ(rgb(img, wall.x(), wall.y()), (std::array<int, 3>{200, 30, 40}));
  EXPECT_EQ(rgb(img, roof.x(), roof.y()), (std::array<int, 3>{20, 60, 210}));
  const auto g = rgb(img, ground.x(), ground.y());
  EXPECT_GT(g[1], g[0]);  // green-grey
  EXPECT_GT(g[1], g[2]);
  EXPECT_EQ(rgb(img, 160, 2), (std::array<int, 3>{158, 189, 219}));  // sky: the clear colour

  // Untagged building: default wall and roof colours differ from each other.
  const ViewCamera cam2 = look_at({23, -40, 25}, {25, 0, 5}, 320, 240, 60);
  const Rgba8Image img2 = renderer.render_image(cam2, opt);
  const auto w2 = cam2.intrinsics.project(cam2.pose.to_camera({25, -5, 4}));
  const auto r2 = cam2.intrinsics.project(cam2.pose.to_camera({25, 0, 10}));
  ASSERT_TRUE(w2 && r2);
  ASSERT_TRUE(w2->x() >= 0 && w2->x() < 320 && w2->y() >= 0 && w2->y() < 240);
  ASSERT_TRUE(r2->x() >= 0 && r2->x() < 320 && r2->y() >= 0 && r2->y() < 240);
  EXPECT_NE(rgb(img2, int(w2->x()), int(w2->y())), rgb(img2, int(r2->x()), int(r2->y())));

  // Lighting: the roof (normal up) is scaled by 0.5 + 0.5 * sun.z.
  opt.lighting = true;
  const Rgba8Image lit = renderer.render_image(cam, opt);
  const double sun_z = 0.76 / std::sqrt(0.35 * 0.35 + 0.55 * 0.55 + 0.76 * 0.76);
  EXPECT_NEAR(rgb(lit, roof.x(), roof.y())[2], 210 * (0.5 + 0.5 * sun_z), 1.5);
  EXPECT_LT(rgb(lit, wall.x(), wall.y())[0], 200);
}

TEST_F(RenderTest, DepthIsLinearAlongTheOpticalAxis) {
  world::model::WorldModel w;
  w.buildings.push_back(box_building(1, -50, 20, 50, 30, 40));  // south face at y = 20
  SceneRenderer renderer(w);
  ViewCamera cam = look_at({0, 0, 10}, {0, 10, 10}, 160, 120, 60);
  const std::vector<float> depth = renderer.render_depth_m(cam);
  ASSERT_EQ(depth.size(), 160u * 120u);
  EXPECT_NEAR(depth[60 * 160 + 80], 20.0, 0.01);
  EXPECT_NEAR(depth[40 * 160 + 5], 20.0, 0.01);  // off-axis: still 20 m along the axis
  // Looking up at 63 degrees: the top rows see the sky above the wall (its top is 56 degrees up).
  ViewCamera up = look_at({0, 0, 10}, {0, 10, 30}, 160, 120, 40);
  const std::vector<float> d2 = renderer.render_depth_m(up);
  EXPECT_TRUE(std::isinf(d2[0]));  // top-left: sky
  EXPECT_TRUE(std::isfinite(d2[119 * 160 + 80]));  // bottom: the wall
}

TEST_F(RenderTest, FitViewShowsTheWholeBox) {
  SceneRenderer renderer(coloured_world());
  const Eigen::AlignedBox3d b = renderer.world_bounds_W();
  EXPECT_NEAR(b.min().x(), -60, 1e-6);
  EXPECT_NEAR(b.max().z(), 10, 1e-6);
  const ViewCamera cam = fit_view(b, 400, 300, 60, -35, 30);
  EXPECT_NEAR(world::camera::optical_axis_direction(cam.pose).elevation_deg, -35, 1e-6);
  EXPECT_NEAR(world::camera::optical_axis_direction(cam.pose).azimuth_grid_deg, 30, 1e-6);
  for (int i = 0; i < 8; ++i) {
    const auto px = cam.intrinsics.project(cam.pose.to_camera(b.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i))));
    ASSERT_TRUE(px.has_value());
    EXPECT_GE(px->x(), 0);
    EXPECT_LE(px->x(), 400);
    EXPECT_GE(px->y(), 0);
    EXPECT_LE(px->y(), 300);
    EXPECT_GT(cam.pose.to_camera(b.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i))).z(), cam.near_m);
  }
}

TEST_F(RenderTest, InvalidOptionsAndInputsAreRejected) {
  RendererOptions bad;
  bad.max_projectors = 0;
  EXPECT_THROW(SceneRenderer(coloured_world(), bad), std::invalid_argument);
  bad = {};
  bad.blend.recency_half_life_s = 0;
  EXPECT_THROW(SceneRenderer(coloured_world(), bad), std::invalid_argument);
  SceneRenderer renderer(coloured_world());
  Projector p;
  p.intrinsics = world::camera::CameraIntrinsics::from_hfov(64, 48, 60);
  EXPECT_THROW(renderer.set_projector(p), std::invalid_argument);  // no image
  p.image = Rgba8Image(64, 48);
  p.pose.q_W_C = Eigen::Quaterniond(2, 0, 0, 0);  // not unit
  EXPECT_THROW(renderer.set_projector(p), std::invalid_argument);
  EXPECT_TRUE(renderer.projector_ids().empty());
}

} // namespace
} // namespace ave::app::render::test
