// Baked textures: baking paints what projectors see, in time order; export -> load round trip.
#include "render_test_support.hpp"

#include "test_support.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace ave::app::render::test {
namespace {

Rgba8Image solid(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  Rgba8Image img(w, h);
  for (std::size_t i = 0; i < img.rgba.size(); i += 4) img.rgba[i] = r, img.rgba[i + 1] = g, img.rgba[i + 2] = b, img.rgba[i + 3] = 255;
  return img;
}

TEST_F(RenderTest, BakeExportLoadRoundTripGivesTheSamePixels) {
  const world::model::WorldModel world = block_world();
  RendererOptions ro;
  ro.atlas_texel_size_m = 0.2;
  SceneRenderer renderer(world, ro);
  DrawOptions facades;
  facades.style = SurfaceStyle::procedural_facades;
  facades.lighting = false;
  facades.projectors = false;
  const ViewCamera pc = look_at({-45, -50, 12}, {0, 0, 6}, 640, 480, 70);
  Projector p;
  p.frame_id = 42;
  p.time_ns = 1000;
  p.intrinsics = pc.intrinsics;
  p.pose = pc.pose;
  p.image = renderer.render_image(pc, facades);
  renderer.set_projector(p);
  EXPECT_TRUE(renderer.baked_surfaces().empty());
  renderer.bake_projectors();
  const std::vector<BakedSurface> baked = renderer.baked_surfaces();
  ASSERT_FALSE(baked.empty());
  bool terrain = false;
  for (const auto& s : baked) {
    terrain = terrain || !s.building;
    ASSERT_EQ(s.sources.size(), 1u);
    EXPECT_EQ(s.sources[0].frame_id, 42);
    EXPECT_EQ(s.sources[0].time_ns, 1000);
    EXPECT_EQ(s.source_index.size(), static_cast<std::size_t>(s.colour.width_px) * s.colour.height_px);
  }
  EXPECT_TRUE(terrain);

  // Baked textures alone (no live projectors) look like the live projection from the same view.
  const ViewCamera view = look_at({-30, -60, 20}, {0, 0, 4}, 320, 240, 60);
  DrawOptions baked_only;
  baked_only.style = SurfaceStyle::plain;
  baked_only.lighting = false;
  baked_only.projectors = false;
  const Rgba8Image from_bake = renderer.render_image(view, baked_only);
  DrawOptions live = baked_only;
  live.projectors = true;
  live.baked_textures = false;
  const Rgba8Image from_live = renderer.render_image(view, live);
  double sum = 0;
  std::size_t n = 0, differing_from_plain = 0;
  for (std::size_t i = 0; i < from_live.rgba.size(); i += 4) {
    const bool plain_live = from_live.rgba[i] == 204 && from_live.rgba[i + 1] == 204 && from_live.rgba[i + 2] == 204;
    if (plain_live) continue;
    bool sky = from_live.rgba[i] == 158 && from_live.rgba[i + 1] == 189 && from_live.rgba[i + 2] == 219;
    if (sky) continue;
    ++n;
    for (std::size_t c = 0; c < 3; ++c) sum += std::abs(from_bake.rgba[i + c] - from_live.rgba[i + c]);
    if (!(from_bake.rgba[i] == 204 && from_bake.rgba[i + 1] == 204 && from_bake.rgba[i + 2] == 204)) ++differing_from_plain;
  }
  ASSERT_GT(n, 320u * 240u / 5);
  EXPECT_GT(static_cast<double>(differing_from_plain) / static_cast<double>(n), 0.97);  // the bake covers what the projector sees
  EXPECT_LT(sum / (3.0 * static_cast<double>(n)), 8.0);  // 0.2 m texels vs the photo: close, not exact

  // A second renderer of the same world restores the same pixels.
  SceneRenderer restored(world, ro);
  EXPECT_EQ(restored.load_baked_surfaces(baked), 0u);
  EXPECT_EQ(restored.render_image(view, baked_only).rgba, from_bake.rgba);
  const std::vector<BakedSurface> again = restored.baked_surfaces();
  ASSERT_EQ(again.size(), baked.size());
  for (std::size_t i = 0; i < baked.size(); ++i) {
    EXPECT_EQ(again[i].building, baked[i].building);
    EXPECT_EQ(again[i].colour.rgba, baked[i].colour.rgba);
    EXPECT_EQ(again[i].source_index, baked[i].source_index);
  }
  // baked_textures = false draws the plain world.
  DrawOptions off = baked_only;
  off.baked_textures = false;
  const Rgba8Image plain = restored.render_image(view, off);
  EXPECT_NE(plain.rgba, from_bake.rgba);

  // Unknown buildings are skipped and counted; a wrong size is an error.
  std::vector<BakedSurface> odd = baked;
  for (auto& s : odd)
    if (s.building) s.building->id += 1000;
  const std::size_t buildings = static_cast<std::size_t>(std::count_if(baked.begin(), baked.end(), [](const BakedSurface& s) { return s.building.has_value(); }));
  EXPECT_EQ(restored.load_baked_surfaces(odd), buildings);
  std::vector<BakedSurface> wrong{baked[0]};
  wrong[0].colour = Rgba8Image(3, 3);
  EXPECT_THROW(restored.load_baked_surfaces(wrong), std::invalid_argument);
}

TEST_F(RenderTest, BakeInTimeOrderNewerReplacesOlder) {
  world::model::WorldModel w;
  w.buildings.push_back(box_building(7, -60, 30, 60, 40, 60));
  SceneRenderer renderer(w);
  const ViewCamera cam = look_at({0, 0, 20}, {0, 30, 20}, 320, 240, 60);
  Projector older;
  older.frame_id = 1;
  older.time_ns = 10;
  older.intrinsics = world::camera::CameraIntrinsics::from_hfov(64, 48, 50);
  older.pose = cam.pose;
  older.image = solid(64, 48, 255, 0, 0);
  Projector newer = older;
  newer.frame_id = 2;
  newer.time_ns = 20;
  newer.image = solid(64, 48, 0, 255, 0);
  // Inserted newest first: the bake must still paint the older one first.
  renderer.set_projector(newer);
  renderer.set_projector(older);
  renderer.bake_projectors(15);  // only the older one
  DrawOptions opt;
  opt.style = SurfaceStyle::plain;
  opt.lighting = false;
  opt.projectors = false;
  EXPECT_EQ(renderer.render_image(cam, opt).pixel(160, 120)[0], 255);
  renderer.bake_projectors();
  std::array<int, 4> px = centre_rgba(renderer.render_image(cam, opt));
  EXPECT_EQ(px[0], 0);
  EXPECT_EQ(px[1], 255);
  const auto surfaces = renderer.baked_surfaces();
  ASSERT_EQ(surfaces.size(), 1u);
  std::set<std::int64_t> frames;
  for (std::int32_t v : surfaces[0].source_index)
    if (v >= 0) frames.insert(surfaces[0].sources[static_cast<std::size_t>(v)].frame_id);
  EXPECT_TRUE(frames.count(2));
}

} // namespace
} // namespace ave::app::render::test
