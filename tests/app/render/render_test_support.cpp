#include "render_test_support.hpp"

#include <cmath>
#include <numbers>

namespace ave::app::render::test {

void RenderTest::SetUp() {
  try {
    context.emplace(OffscreenContext::create());
  } catch (const RenderError& e) {
    GTEST_SKIP() << "no offscreen OpenGL 3.3 context (Mesa/EGL missing?): " << e.what();
  }
}

world::model::Mesh box_mesh(double x0, double y0, double x1, double y1, double z0, double z1) {
  world::model::Mesh m;
  const Eigen::Vector2d ring[4] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  double u = 0;
  auto add = [&](const Eigen::Vector3d& p, const Eigen::Vector3f& n, const Eigen::Vector2f& uv) {
    m.positions_m.push_back(p);
    m.normals.push_back(n);
    m.uvs_m.push_back(uv);
    return static_cast<std::uint32_t>(m.positions_m.size() - 1);
  };
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d a = ring[i], b = ring[(i + 1) % 4];
    const Eigen::Vector2d d = b - a;
    const double len = d.norm();
    const Eigen::Vector3f n(static_cast<float>(d.y() / len), static_cast<float>(-d.x() / len), 0.0f);
    const float h = static_cast<float>(z1 - z0), u0 = static_cast<float>(u), u1 = static_cast<float>(u + len);
    const auto a0 = add({a.x(), a.y(), z0}, n, {u0, 0}), b0 = add({b.x(), b.y(), z0}, n, {u1, 0});
    const auto b1 = add({b.x(), b.y(), z1}, n, {u1, h}), a1 = add({a.x(), a.y(), z1}, n, {u0, h});
    m.indices.insert(m.indices.end(), {a0, b0, b1, a0, b1, a1});
    u += len;
  }
  const Eigen::Vector3f up(0, 0, 1);
  std::uint32_t r[4];
  for (int i = 0; i < 4; ++i)
    r[i] = add({ring[i].x(), ring[i].y(), z1}, up, {static_cast<float>(ring[i].x()), static_cast<float>(ring[i].y())});
  m.indices.insert(m.indices.end(), {r[0], r[1], r[2], r[0], r[2], r[3]});
  return m;
}

world::model::Mesh ground_mesh(double half, double spacing) {
  world::model::Mesh m;
  auto height = [](double x, double y) { return 0.3 * std::sin(x / 17.0) * std::cos(y / 23.0); };
  const int cells = static_cast<int>(std::lround(2 * half / spacing));
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      const double xa = -half + i * spacing, ya = -half + j * spacing, xb = xa + spacing, yb = ya + spacing;
      const Eigen::Vector3d p00(xa, ya, height(xa, ya)), p10(xb, ya, height(xb, ya)), p11(xb, yb, height(xb, yb)),
          p01(xa, yb, height(xa, yb));
      for (const auto& tri : {std::array{p00, p10, p11}, std::array{p00, p11, p01}}) {
        const Eigen::Vector3f n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalized().cast<float>();
        for (const auto& p : tri) {
          m.positions_m.push_back(p);
          m.normals.push_back(n);
          m.uvs_m.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
          m.indices.push_back(static_cast<std::uint32_t>(m.positions_m.size() - 1));
        }
      }
    }
  return m;
}

world::model::BuiltBuilding box_building(std::int64_t osm_id, double x0, double y0, double x1, double y1, double height_m,
                                  std::optional<world::model::Rgb8> wall, std::optional<world::model::Rgb8> roof) {
  world::model::BuiltBuilding b;
  b.id = {world::model::OsmType::way, osm_id};
  b.base_z_m = -1.0;
  world::model::BuiltVolume v;
  v.id = b.id;
  v.shape.height_m = height_m + 1.0;
  v.shape.building_colour = wall;
  v.shape.roof_colour = roof;
  v.mesh = box_mesh(x0, y0, x1, y1, -1.0, height_m);
  b.volumes.push_back(std::move(v));
  return b;
}

world::model::WorldModel block_world() {
  world::model::WorldModel w;
  w.buildings.push_back(box_building(101, -22, -20, -8, -8, 14));
  w.buildings.push_back(box_building(102, 6, -22, 20, -6, 20));
  w.buildings.push_back(box_building(103, 8, 6, 18, 20, 11));
  w.buildings.push_back(box_building(104, -20, 8, -6, 18, 17));
  w.terrain = ground_mesh(80, 10);
  return w;
}

ViewCamera look_at(const Eigen::Vector3d& from, const Eigen::Vector3d& at, int w, int h, double hfov_deg) {
  ViewCamera c;
  c.intrinsics = world::camera::CameraIntrinsics::from_hfov(w, h, hfov_deg);
  const Eigen::Vector3d f = (at - from).normalized();
  const Eigen::Vector3d right = f.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = f.cross(right).normalized();
  Eigen::Matrix3d r;
  r.col(0) = right, r.col(1) = down, r.col(2) = f;
  c.pose.q_W_C = Eigen::Quaterniond(r).normalized();
  c.pose.p_W_m = from;
  c.near_m = 0.5;
  c.far_m = 1000;
  return c;
}

std::array<int, 4> centre_rgba(const Rgba8Image& image) {
  const std::uint8_t* p = image.pixel(image.width_px / 2, image.height_px / 2);
  return {p[0], p[1], p[2], p[3]};
}

Rgba8Image diff_image(const Rgba8Image& a, const Rgba8Image& b, int gain) {
  Rgba8Image d(a.width_px, a.height_px);
  for (int y = 0; y < a.height_px; ++y)
    for (int x = 0; x < a.width_px; ++x) {
      for (int c = 0; c < 3; ++c)
        d.pixel(x, y)[c] = static_cast<std::uint8_t>(std::min(255, gain * std::abs(a.pixel(x, y)[c] - b.pixel(x, y)[c])));
      d.pixel(x, y)[3] = 255;
    }
  return d;
}

} // namespace ave::app::render::test
