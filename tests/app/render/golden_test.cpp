// Screenshots compared with golden PNGs made by this renderer (tests/app/render/golden/). Regenerate
// with AVE_UPDATE_GOLDENS=1 after a deliberate change, and look at them before committing.
// On failure the actual image and a diff (x8) are written to the test's build directory.
#include "render_test_support.hpp"

#include "test_support.hpp"

#include <cstdlib>

namespace ave::app::render::test {
namespace {

constexpr int golden_tolerance = 4;                  // per channel, 8-bit levels
constexpr double allowed_outlier_share = 0.002;  // rasterisation of edges and lines may differ

void check_golden(const Rgba8Image& actual, const std::string& name) {
  const auto golden = ave::test::source_dir() / "tests" / "app" / "render" / "golden" / (name + ".png");
  const char* update = std::getenv("AVE_UPDATE_GOLDENS");
  if (update != nullptr && std::string(update) == "1") {
    write_png(golden, actual);
    std::printf("updated %s\n", golden.c_str());
    return;
  }
  ASSERT_TRUE(std::filesystem::exists(golden)) << golden << " is missing (run with AVE_UPDATE_GOLDENS=1)";
  const Rgba8Image expected = read_image(golden);
  ASSERT_EQ(expected.width_px, actual.width_px);
  ASSERT_EQ(expected.height_px, actual.height_px);
  std::size_t outliers = 0;
  int worst = 0;
  for (std::size_t i = 0; i < actual.rgba.size(); i += 4) {
    int d = 0;
    for (std::size_t c = 0; c < 3; ++c) d = std::max(d, std::abs(actual.rgba[i + c] - expected.rgba[i + c]));
    worst = std::max(worst, d);
    if (d > golden_tolerance) ++outliers;
  }
  const double share = static_cast<double>(outliers) / static_cast<double>(actual.rgba.size() / 4);
  if (share > allowed_outlier_share) {
    const auto dir = std::filesystem::current_path();
    write_png(dir / (name + "_actual.png"), actual);
    write_png(dir / (name + "_diff.png"), diff_image(actual, expected));
    ADD_FAILURE() << name << ": " << outliers << " pixels differ by more than " << golden_tolerance << " (worst " << worst
                  << "); actual: " << (dir / (name + "_actual.png")).string()
                  << ", diff: " << (dir / (name + "_diff.png")).string();
  }
}

world::model::WorldModel golden_world() {
  world::model::WorldModel w = block_world();
  w.buildings[0].volumes[0].shape.building_colour = world::model::Rgb8{180, 70, 60};
  w.buildings[1].volumes[0].shape.roof_colour = world::model::Rgb8{60, 90, 170};
  w.buildings[2].volumes[0].shape.building_colour = world::model::Rgb8{230, 220, 150};
  w.buildings[2].volumes[0].shape.roof_colour = world::model::Rgb8{90, 90, 90};
  return w;
}

TEST_F(RenderTest, GoldenLitOsmColours) {
  SceneRenderer renderer(golden_world());
  DrawOptions opt;
  check_golden(renderer.render_image(look_at({-55, -70, 45}, {0, 0, 0}, 320, 240, 50), opt), "lit_osm");
  // fit_view of the whole world (the terrain dominates)
  check_golden(renderer.render_image(fit_view(renderer.world_bounds_W(), 160, 120, 60, -35, 30), opt), "lit_osm_fit");
}

TEST_F(RenderTest, GoldenProceduralFacades) {
  SceneRenderer renderer(golden_world());
  DrawOptions opt;
  opt.style = SurfaceStyle::procedural_facades;
  opt.lighting = false;
  check_golden(renderer.render_image(look_at({-40, -45, 14}, {0, 0, 6}, 320, 240, 70), opt), "facades");
}

TEST_F(RenderTest, GoldenProjectorWithFrusta) {
  SceneRenderer renderer(golden_world());
  DrawOptions facades;
  facades.style = SurfaceStyle::procedural_facades;
  facades.lighting = false;
  const ViewCamera pc = look_at({-45, -50, 12}, {0, 0, 6}, 320, 240, 70);
  Projector p;
  p.frame_id = 1;
  p.intrinsics = pc.intrinsics;
  p.pose = pc.pose;
  p.image = renderer.render_image(pc, facades);
  renderer.set_projector(p);
  renderer.set_overlay_lines({OverlayLine{{{-60, -60, 1}, {0, -40, 1}, {60, -60, 1}}, {0, 1, 1, 1}, false}});
  DrawOptions opt;
  opt.style = SurfaceStyle::plain;
  opt.frusta = true;
  opt.frustum_length_m = 15;
  check_golden(renderer.render_image(look_at({-80, -95, 60}, {0, 0, 0}, 320, 240, 60), opt), "projector_frusta");
}

} // namespace
} // namespace ave::app::render::test
