#pragma once
// A small world for the viewer's tests, made by hand: flat terrain and a few box buildings of
// distinct heights, anchored in Monaco (UTM 32N). Known geometry, no GDAL, builds in microseconds.
#include "ave/base/geo/world_frame.hpp"
#include "ave/world/model/world_model.hpp"

#include <array>
#include <cstdint>

namespace ave::app::viewer::test {

// Appends one planar quad (corners counter-clockwise seen from outside) to `mesh`.
inline void add_quad(world::model::Mesh& mesh, const std::array<Eigen::Vector3d, 4>& c) {
  const Eigen::Vector3d n = (c[1] - c[0]).cross(c[2] - c[0]).normalized();
  const auto base = static_cast<std::uint32_t>(mesh.positions_m.size());
  const Eigen::Vector3d u = (c[1] - c[0]).normalized();
  const Eigen::Vector3d v = n.cross(u);
  for (const auto& p : c) {
    mesh.positions_m.push_back(p);
    mesh.normals.push_back(n.cast<float>());
    mesh.uvs_m.emplace_back(static_cast<float>((p - c[0]).dot(u)), static_cast<float>((p - c[0]).dot(v)));
  }
  for (const std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) mesh.indices.push_back(base + i);
}

// A closed box [x0, x1] x [y0, y1] x [z0, z1] with outward faces.
inline world::model::Mesh box_mesh(double x0, double y0, double x1, double y1, double z0, double z1) {
  world::model::Mesh m;
  const auto P = [](double x, double y, double z) { return Eigen::Vector3d(x, y, z); };
  add_quad(m, {P(x0, y0, z0), P(x1, y0, z0), P(x1, y0, z1), P(x0, y0, z1)});  // south wall, normal -y
  add_quad(m, {P(x1, y0, z0), P(x1, y1, z0), P(x1, y1, z1), P(x1, y0, z1)});  // east, +x
  add_quad(m, {P(x1, y1, z0), P(x0, y1, z0), P(x0, y1, z1), P(x1, y1, z1)});  // north, +y
  add_quad(m, {P(x0, y1, z0), P(x0, y0, z0), P(x0, y0, z1), P(x0, y1, z1)});  // west, -x
  add_quad(m, {P(x0, y0, z1), P(x1, y0, z1), P(x1, y1, z1), P(x0, y1, z1)});  // roof, +z
  add_quad(m, {P(x0, y1, z0), P(x1, y1, z0), P(x1, y0, z0), P(x0, y0, z0)});  // floor, -z
  return m;
}

// Terrain: a flat square of half-size `half_m` at z = 0; buildings: a 3 x 3 grid of boxes
// 20 m wide, 40 m apart, 10..42 m tall, centred on the anchor.
inline world::model::WorldModel make_test_world(double half_m = 150.0) {
  world::model::WorldModel w;
  const base::geo::WorldFrame frame(base::geo::Geodetic{43.7384, 7.4246});
  w.anchor.lat_deg = 43.7384;
  w.anchor.lon_deg = 7.4246;
  w.anchor.utm_zone = frame.projection().zone().zone;
  w.anchor.northern_hemisphere = frame.projection().zone().northern;
  w.anchor.easting_m = frame.origin_easting_m();
  w.anchor.northing_m = frame.origin_northing_m();
  w.attribution = "AVE viewer test world";
  world::model::Mesh terrain;
  add_quad(terrain, {Eigen::Vector3d(-half_m, -half_m, 0), Eigen::Vector3d(half_m, -half_m, 0),
                     Eigen::Vector3d(half_m, half_m, 0), Eigen::Vector3d(-half_m, half_m, 0)});
  w.terrain = terrain;
  std::int64_t id = 1000;
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      world::model::BuiltBuilding b;
      b.id = world::model::OsmId{world::model::OsmType::way, ++id};
      b.tags = {{"building", "yes"}};
      b.base_z_m = 0;
      world::model::BuiltVolume v;
      v.id = b.id;
      const double cx = 40.0 * i, cy = 40.0 * j, h = 10.0 + 4.0 * ((i + 1) * 3 + (j + 1));
      v.shape.height_m = h;
      v.mesh = box_mesh(cx - 10, cy - 10, cx + 10, cy + 10, 0, h);
      b.volumes.push_back(v);
      w.buildings.push_back(b);
    }
  }
  return w;
}

} // namespace ave::app::viewer::test
