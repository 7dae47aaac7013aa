#pragma once
// Shared fixtures of the ave_render tests: an offscreen context (skip when there is none), small
// hand-made worlds whose geometry is known exactly, camera helpers and image statistics.
#include "ave/app/render/gl_context.hpp"
#include "ave/app/render/scene_renderer.hpp"

#include <gtest/gtest.h>

#include <optional>
#include <string>

namespace ave::app::render::test {

// Creates the context in SetUp; GTEST_SKIPs with the reason when EGL gives none.
class RenderTest : public ::testing::Test {
protected:
  void SetUp() override;
  std::optional<OffscreenContext> context;
};

// A closed box without floor: 4 walls and a flat roof; uvs in metres (walls: along the ring, up).
world::model::Mesh box_mesh(double x0, double y0, double x1, double y1, double z0, double z1);
// Gently undulating ground over [-half, half]^2 at `spacing_m`, flat-shaded, heights within ±0.3 m.
world::model::Mesh ground_mesh(double half_m, double spacing_m);
// One building from a box, with optional colours.
world::model::BuiltBuilding box_building(std::int64_t osm_id, double x0, double y0, double x1, double y1, double height_m,
                                  std::optional<world::model::Rgb8> wall = std::nullopt,
                                  std::optional<world::model::Rgb8> roof = std::nullopt);
// Four buildings around the origin plus ground: the projection tests' block.
world::model::WorldModel block_world();

// A camera at `from` looking at `at` (no roll), hfov degrees.
ViewCamera look_at(const Eigen::Vector3d& from, const Eigen::Vector3d& at, int w, int h, double hfov_deg);

// The RGBA of the pixel at the image centre, by value.
std::array<int, 4> centre_rgba(const Rgba8Image& image);

// Per-channel absolute difference image (alpha 255) and its statistics.
Rgba8Image diff_image(const Rgba8Image& a, const Rgba8Image& b, int gain = 8);

} // namespace ave::app::render::test
