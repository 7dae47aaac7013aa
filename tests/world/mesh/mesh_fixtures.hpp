#pragma once
// Footprints shared by the mesh tests, generated here (nothing from ../shared).
#include "ave/world/model/geometry.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace ave::world::test {

inline model::Ring2 ring(std::vector<Eigen::Vector2d> points) { return model::Ring2{std::move(points)}; }

inline model::Polygon2 rectangle(double x0, double y0, double width_m, double depth_m) {
  return model::Polygon2{ring({{x0, y0}, {x0 + width_m, y0}, {x0 + width_m, y0 + depth_m}, {x0, y0 + depth_m}}), {}};
}

// An L: a 20 x 20 square without its 10 x 10 upper-right quarter (area 300 m²).
inline model::Polygon2 l_shape(double x0, double y0) {
  return model::Polygon2{ring({{x0, y0}, {x0 + 20, y0}, {x0 + 20, y0 + 10}, {x0 + 10, y0 + 10}, {x0 + 10, y0 + 20},
                        {x0, y0 + 20}}),
                  {}};
}

// A 30 x 20 block around a 10 x 6 courtyard (area 540 m²); the hole given clockwise.
inline model::Polygon2 courtyard(double x0, double y0) {
  return model::Polygon2{rectangle(x0, y0, 30, 20).outer,
                  {ring({{x0 + 10, y0 + 7}, {x0 + 10, y0 + 13}, {x0 + 20, y0 + 13}, {x0 + 20, y0 + 7}})}};
}

// A comb: a 40 x 5 spine with four 5 x 10 teeth (area 400 m²).
inline model::Polygon2 comb(double x0, double y0) {
  const std::vector<std::array<double, 2>> xy{{0, 0},   {40, 0},  {40, 15}, {35, 15}, {35, 5}, {30, 5},
                                              {30, 15}, {25, 15}, {25, 5},  {20, 5},  {20, 15}, {15, 15},
                                              {15, 5},  {10, 5},  {10, 15}, {5, 15},  {5, 5},  {0, 5}};
  model::Polygon2 p;
  for (const auto& q : xy) p.outer.points_m.emplace_back(x0 + q[0], y0 + q[1]);
  return p;
}

// Random polygons star-shaped about (cx, cy): strictly increasing angles, radii in [r_min, r_max].
inline std::vector<model::Polygon2> random_stars(unsigned seed, int count, double cx, double cy) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> vertices(3, 24);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<model::Polygon2> out;
  for (int i = 0; i < count; ++i) {
    const int n = vertices(rng);
    const double r_max = 5.0 + 25.0 * unit(rng);
    const double r_min = r_max * (0.2 + 0.7 * unit(rng));
    model::Polygon2 polygon;
    for (int k = 0; k < n; ++k) {
      const double angle = 2.0 * std::numbers::pi * (k + 0.1 + 0.8 * unit(rng)) / n;
      const double r = r_min + (r_max - r_min) * unit(rng);
      polygon.outer.points_m.emplace_back(cx + r * std::cos(angle), cy + r * std::sin(angle));
    }
    out.push_back(std::move(polygon));
  }
  return out;
}

} // namespace ave::world::test
