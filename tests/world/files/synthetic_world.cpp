#include "synthetic_world.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cmath>

namespace ave::world::test {
namespace {

// Appends a planar quad a, b, c, d (counter-clockwise seen from where `normal` points).
void add_quad(model::Mesh& m, const std::array<Eigen::Vector3d, 4>& q, const Eigen::Vector3f& normal) {
  const auto base = static_cast<std::uint32_t>(m.positions_m.size());
  // Texture coordinates in metres along the face: the first edge is u, the last edge is v.
  const Eigen::Vector3d u_axis = (q[1] - q[0]).normalized();
  const Eigen::Vector3d v_axis = (q[3] - q[0]).normalized();
  for (const Eigen::Vector3d& p : q) {
    m.positions_m.push_back(p);
    m.normals.push_back(normal);
    m.uvs_m.emplace_back(static_cast<float>((p - q[0]).dot(u_axis)), static_cast<float>((p - q[0]).dot(v_axis)));
  }
  for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
}

} // namespace

model::Mesh box_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, bool open_top) {
  model::Mesh m;
  const double x0 = lo.x(), y0 = lo.y(), z0 = lo.z(), x1 = hi.x(), y1 = hi.y(), z1 = hi.z();
  using V = Eigen::Vector3d;
  add_quad(m, {V(x0, y0, z0), V(x1, y0, z0), V(x1, y0, z1), V(x0, y0, z1)}, {0, -1, 0});  // south
  add_quad(m, {V(x1, y0, z0), V(x1, y1, z0), V(x1, y1, z1), V(x1, y0, z1)}, {1, 0, 0});   // east
  add_quad(m, {V(x1, y1, z0), V(x0, y1, z0), V(x0, y1, z1), V(x1, y1, z1)}, {0, 1, 0});   // north
  add_quad(m, {V(x0, y1, z0), V(x0, y0, z0), V(x0, y0, z1), V(x0, y1, z1)}, {-1, 0, 0});  // west
  add_quad(m, {V(x0, y0, z0), V(x0, y1, z0), V(x1, y1, z0), V(x1, y0, z0)}, {0, 0, -1});  // bottom
  if (!open_top) add_quad(m, {V(x0, y0, z1), V(x1, y0, z1), V(x1, y1, z1), V(x0, y1, z1)}, {0, 0, 1});
  return m;
}

model::Mesh pyramid_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double height_m) {
  model::Mesh m;
  const double z = lo.z();
  const Eigen::Vector3d apex(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), z + height_m);
  const std::array<Eigen::Vector3d, 4> corners{Eigen::Vector3d(lo.x(), lo.y(), z), Eigen::Vector3d(hi.x(), lo.y(), z),
                                               Eigen::Vector3d(hi.x(), hi.y(), z), Eigen::Vector3d(lo.x(), hi.y(), z)};
  for (std::size_t i = 0; i < 4; ++i) {
    const Eigen::Vector3d& a = corners[i];
    const Eigen::Vector3d& b = corners[(i + 1) % 4];
    const Eigen::Vector3f n = (b - a).cross(apex - a).normalized().cast<float>();
    const auto base = static_cast<std::uint32_t>(m.positions_m.size());
    for (const Eigen::Vector3d* p : {&a, &b, &apex}) {
      m.positions_m.push_back(*p);
      m.normals.push_back(n);
      m.uvs_m.emplace_back(static_cast<float>(p->x() - a.x()), static_cast<float>(p->y() - a.y()));
    }
    for (std::uint32_t k : {0u, 1u, 2u}) m.indices.push_back(base + k);
  }
  return m;
}

model::Mesh terrain_grid(int n, double spacing_m) {
  model::Mesh m;
  const double half = 0.5 * (n - 1) * spacing_m;
  // z = 50 + 0.02 x + 0.01 y: a plane, so every vertex has the same normal.
  const Eigen::Vector3f normal = Eigen::Vector3d(-0.02, -0.01, 1.0).normalized().cast<float>();
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = i * spacing_m - half;
      const double y = j * spacing_m - half;
      m.positions_m.emplace_back(x, y, 50.0 + 0.02 * x + 0.01 * y);
      m.normals.push_back(normal);
      m.uvs_m.emplace_back(static_cast<float>(x), static_cast<float>(y));
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const auto a = static_cast<std::uint32_t>(j * n + i);
      const auto b = a + 1;
      const auto c = a + static_cast<std::uint32_t>(n);
      const auto d = c + 1;
      for (std::uint32_t k : {a, b, d, a, d, c}) m.indices.push_back(k);
    }
  return m;
}

model::WorldModel synthetic_world() {
  model::WorldModel w;
  w.anchor = {52.5163, 13.3777, 33, true, 390000.0, 5819000.0};
  w.attribution = "© OpenStreetMap contributors; SRTM data courtesy of NASA/USGS";

  model::BuiltBuilding box;
  box.id = {model::OsmType::way, 100};
  box.tags = {{"building", "yes"}, {"building:levels", "3"}};
  box.base_z_m = 50.0;
  model::BuiltVolume box_volume;
  box_volume.id = box.id;
  box_volume.shape.height_m = 10.0;
  box_volume.shape.height_source = model::HeightSource::levels;
  box_volume.mesh = box_mesh({10, 30, 50}, {20, 45, 60});
  box.volumes.push_back(box_volume);
  w.buildings.push_back(box);

  model::BuiltBuilding tower;
  tower.id = {model::OsmType::relation, 200};
  tower.tags = {{"building", "yes"}, {"name", "Turm am Platz"}, {"type", "building"}};
  tower.base_z_m = 52.0;
  model::BuiltVolume low;
  low.id = {model::OsmType::way, 201};
  low.shape.height_m = 6.0;
  low.shape.building_colour = model::Rgb8{200, 30, 30};
  low.shape.roof_colour = model::Rgb8{50, 50, 50};
  low.shape.height_source = model::HeightSource::tagged_height;
  low.mesh = box_mesh({100, -20, 52}, {120, 0, 58});
  model::BuiltVolume high;
  high.id = {model::OsmType::way, 202};
  high.shape.min_height_m = 6.0;
  high.shape.height_m = 28.0;
  high.shape.roof_height_m = 5.0;
  high.shape.roof_shape = model::RoofShape::pyramidal;
  high.shape.building_colour = model::Rgb8{30, 30, 200};
  high.shape.height_source = model::HeightSource::tagged_height;
  high.mesh = box_mesh({105, -15, 58}, {115, -5, 75}, /*open_top=*/true);
  high.mesh.append(pyramid_mesh({105, -15, 75}, {115, -5, 75}, 5.0));
  tower.volumes.push_back(low);
  tower.volumes.push_back(high);
  w.buildings.push_back(tower);

  w.terrain = terrain_grid(11, 20.0);
  return w;
}

} // namespace ave::world::test
