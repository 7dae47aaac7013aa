// World geometry on the GPU (see world_geometry.hpp).
#include "world_geometry.hpp"

#include "gl_util.hpp"

#include "ave/base/geo/world_frame.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>

namespace ave::app::render::detail {
namespace {

constexpr int atlas_padding_texels = 2;
constexpr int max_page_size = 4096;

enum SurfaceKind : std::uint8_t { kind_wall = 0, kind_roof = 1, kind_terrain = 2, kind_floor = 3 };

// Attributes 0-5 of world.vert (shader_program.hpp).
struct Vertex {
  float pos[3];
  float normal[3];
  float uv[2];
  std::uint8_t colour[4];  // rgb, kind
  std::uint32_t hash;
  float atlas[3];  // texel x, texel y (in its page), page
};
static_assert(sizeof(Vertex) == 52);

// Attributes 6-8 of world.vert, read by the bake program only.
struct BakeVertex {
  float pos[3];        // W, on the triangle's plane, for the grown atlas corner
  float chart[4];      // x0, y0, x1, y1 in page texels
  float atlas[2];      // grown corner, page texels
};
static_assert(sizeof(BakeVertex) == 36);

std::uint32_t hash_osm_id(const world::model::OsmId& id) {
  // splitmix64 of type and id: the same building gets the same facade on every run and platform.
  std::uint64_t x = (static_cast<std::uint64_t>(id.type) << 60) ^ static_cast<std::uint64_t>(id.id);
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  x ^= x >> 31;
  return static_cast<std::uint32_t>(x ^ (x >> 32));
}

std::uint8_t to_byte(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v * 255.0), 0L, 255L)); }

} // namespace

WorldGeometry::WorldGeometry(const world::model::WorldModel& world, double atlas_texel_size_m) {
  std::vector<Vertex> vertices;
  std::vector<Eigen::Vector3d> positions;  // per vertex, double, for atlas layout
  std::vector<std::size_t> surface_first;
  const std::array<std::uint8_t, 3> default_wall{to_byte(0.86), to_byte(0.82), to_byte(0.74)};
  const std::array<std::uint8_t, 3> default_roof{to_byte(0.62), to_byte(0.38), to_byte(0.32)};
  const std::array<std::uint8_t, 3> terrain_colour{to_byte(0.56), to_byte(0.62), to_byte(0.50)};

  auto add_mesh = [&](const world::model::Mesh& mesh, std::uint32_t hash, const world::model::BuildingShape* shape) {
    const std::size_t nv = mesh.positions_m.size();
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      const std::uint32_t i0 = mesh.indices[t], i1 = mesh.indices[t + 1], i2 = mesh.indices[t + 2];
      if (i0 >= nv || i1 >= nv || i2 >= nv) throw std::invalid_argument("world mesh index out of range");
      const Eigen::Vector3d face = (mesh.positions_m[i1] - mesh.positions_m[i0])
                                       .cross(mesh.positions_m[i2] - mesh.positions_m[i0]);
      const Eigen::Vector3f face_n = face.norm() > 0 ? Eigen::Vector3f(face.normalized().cast<float>())
                                                     : Eigen::Vector3f::UnitZ();
      for (std::uint32_t i : {i0, i1, i2}) {
        Vertex v{};
        const Eigen::Vector3d& p = mesh.positions_m[i];
        const Eigen::Vector3f n = i < mesh.normals.size() && mesh.normals[i].norm() > 0.5f ? mesh.normals[i] : face_n;
        const Eigen::Vector2f uv = i < mesh.uvs_m.size() ? mesh.uvs_m[i] : Eigen::Vector2f(float(p.x()), float(p.y()));
        // W is already anchor-relative; float_offset checks that float keeps millimetres here.
        const Eigen::Vector3f pf = base::geo::float_offset(p, Eigen::Vector3d::Zero());
        for (int k = 0; k < 3; ++k) v.pos[k] = pf[k], v.normal[k] = n[k];
        v.uv[0] = uv.x(), v.uv[1] = uv.y();
        std::array<std::uint8_t, 3> c = terrain_colour;
        std::uint8_t kind = kind_terrain;
        if (shape != nullptr) {
          // Roof faces are those facing up (the mesh builder does not mark them): slopes up to
          // about 73 degrees count as roof; faces pointing down are floors (wall colour).
          if (face_n.z() > 0.3f) {
            kind = kind_roof;
            c = shape->roof_colour ? std::array<std::uint8_t, 3>{shape->roof_colour->r, shape->roof_colour->g,
                                                                  shape->roof_colour->b}
                                   : default_roof;
          } else {
            kind = face_n.z() < -0.3f ? kind_floor : kind_wall;
            c = shape->building_colour ? std::array<std::uint8_t, 3>{shape->building_colour->r,
                                                                      shape->building_colour->g,
                                                                      shape->building_colour->b}
                                       : default_wall;
          }
        }
        v.colour[0] = c[0], v.colour[1] = c[1], v.colour[2] = c[2], v.colour[3] = kind;
        v.hash = hash;
        vertices.push_back(v);
        positions.push_back(p);
        bounds_.extend(p);
      }
    }
  };
  for (const auto& b : world.buildings) {
    const std::size_t first = vertices.size();
    for (const auto& vol : b.volumes) add_mesh(vol.mesh, hash_osm_id(b.id), &vol.shape);
    if (vertices.size() == first) continue;
    surfaces_.push_back({b.id, 0, 0, {}});
    surface_first.push_back(first);
  }
  if (world.terrain && !world.terrain->indices.empty()) {
    surface_first.push_back(vertices.size());
    add_mesh(*world.terrain, 0x5eed1234u, nullptr);
    surfaces_.push_back({std::nullopt, 0, 0, {}});
  }
  surface_first.push_back(vertices.size());
  if (bounds_.isEmpty()) bounds_.extend(Eigen::Vector3d::Zero());

  // Atlas: per surface, then surfaces into pages.
  GLint max_texture = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_texture);
  const int page_limit = std::min(max_page_size, static_cast<int>(max_texture));
  std::vector<SurfaceAtlas> atlases;
  std::vector<std::array<int, 2>> sizes;
  for (std::size_t s = 0; s < surfaces_.size(); ++s) {
    std::vector<Eigen::Vector3d> tris(positions.begin() + static_cast<std::ptrdiff_t>(surface_first[s]),
                                      positions.begin() + static_cast<std::ptrdiff_t>(surface_first[s + 1]));
    atlases.push_back(layout_surface_atlas(tris, atlas_texel_size_m, atlas_padding_texels, page_limit));
    surfaces_[s].width = atlases.back().width;
    surfaces_[s].height = atlases.back().height;
    sizes.push_back({surfaces_[s].width, surfaces_[s].height});
  }
  // The smallest power-of-two page that holds everything on one page, else the largest pages.
  page_size_ = page_limit;
  for (int p = 256; p < page_limit; p *= 2) {
    bool fits = true;
    for (const auto& sz : sizes) fits = fits && sz[0] <= p && sz[1] <= p;
    if (!fits) continue;
    int pages = 0;
    pack_into_pages(sizes, p, pages);
    if (pages <= 1) {
      page_size_ = p;
      break;
    }
  }
  const std::vector<PagePlacement> placement = pack_into_pages(sizes, page_size_, page_count_);
  std::vector<BakeVertex> bake(vertices.size());
  for (std::size_t s = 0; s < surfaces_.size(); ++s) {
    surfaces_[s].place = placement[s];
    const Eigen::Vector2d offset(placement[s].x, placement[s].y);
    const auto& atlas = atlases[s];
    for (std::size_t t = 0; t < atlas.corners_texel.size(); ++t) {
      const std::size_t v0 = surface_first[s] + 3 * t;
      std::array<Eigen::Vector2d, 3> c;
      for (std::size_t k = 0; k < 3; ++k) {
        c[k] = atlas.corners_texel[t][k] + offset;
        vertices[v0 + k].atlas[0] = static_cast<float>(c[k].x());
        vertices[v0 + k].atlas[1] = static_cast<float>(c[k].y());
        vertices[v0 + k].atlas[2] = static_cast<float>(placement[s].page);
      }
      // Grow the triangle by one texel about its incentre (every edge moves out by one texel)
      // and carry the world position along by the triangle's affine map, so the bake also
      // paints texels whose centres lie just outside the triangle; the chart rectangle bounds it.
      const double a = (c[1] - c[2]).norm(), b = (c[0] - c[2]).norm(), cc = (c[0] - c[1]).norm();
      const Eigen::Vector2d e1 = c[1] - c[0], e2 = c[2] - c[0];
      const double det = e1.x() * e2.y() - e1.y() * e2.x();
      const double perimeter = a + b + cc;
      const ChartRect& r = atlas.charts[t];
      for (std::size_t k = 0; k < 3; ++k) {
        BakeVertex& bv = bake[v0 + k];
        Eigen::Vector2d grown = c[k];
        Eigen::Vector3d pos = positions[v0 + k];
        if (std::abs(det) > 1e-9 && perimeter > 0) {
          const Eigen::Vector2d incentre = (a * c[0] + b * c[1] + cc * c[2]) / perimeter;
          const double inradius = std::abs(det) / perimeter;  // area*2 / perimeter
          grown = incentre + (c[k] - incentre) * ((inradius + 1.0) / inradius);
          Eigen::Matrix2d m;
          m << e1.x(), e2.x(), e1.y(), e2.y();
          const Eigen::Vector2d bary = m.inverse() * (grown - c[0]);
          pos = positions[v0] + bary.x() * (positions[v0 + 1] - positions[v0]) +
                bary.y() * (positions[v0 + 2] - positions[v0]);
        }
        for (int q = 0; q < 3; ++q) bv.pos[q] = static_cast<float>(pos[q]);
        bv.atlas[0] = static_cast<float>(grown.x()), bv.atlas[1] = static_cast<float>(grown.y());
        bv.chart[0] = static_cast<float>(offset.x() + r.x), bv.chart[1] = static_cast<float>(offset.y() + r.y);
        bv.chart[2] = static_cast<float>(offset.x() + r.x + r.width);
        bv.chart[3] = static_cast<float>(offset.y() + r.y + r.height);
      }
    }
  }

  if (vertices.size() > static_cast<std::size_t>(std::numeric_limits<GLsizei>::max()))
    throw std::invalid_argument("world too large for one vertex buffer");
  vertex_count_ = static_cast<GLsizei>(vertices.size());
  vao_ = gl::make_vertex_array();
  vbo_ = gl::make_buffer();
  bake_vbo_ = gl::make_buffer();
  glBindVertexArray(vao_.get());
  glBindBuffer(GL_ARRAY_BUFFER, vbo_.get());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(Vertex)), vertices.data(),
               GL_STATIC_DRAW);
  auto offset_of = [](std::size_t bytes) { return reinterpret_cast<const void*>(bytes); };
  constexpr GLsizei stride = sizeof(Vertex);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, offset_of(offsetof(Vertex, pos)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, offset_of(offsetof(Vertex, normal)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, stride, offset_of(offsetof(Vertex, uv)));
  glEnableVertexAttribArray(3);
  glVertexAttribPointer(3, 4, GL_UNSIGNED_BYTE, GL_TRUE, stride, offset_of(offsetof(Vertex, colour)));
  glEnableVertexAttribArray(4);
  glVertexAttribIPointer(4, 1, GL_UNSIGNED_INT, stride, offset_of(offsetof(Vertex, hash)));
  glEnableVertexAttribArray(5);
  glVertexAttribPointer(5, 3, GL_FLOAT, GL_FALSE, stride, offset_of(offsetof(Vertex, atlas)));
  glBindBuffer(GL_ARRAY_BUFFER, bake_vbo_.get());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(bake.size() * sizeof(BakeVertex)), bake.data(),
               GL_STATIC_DRAW);
  constexpr GLsizei bstride = sizeof(BakeVertex);
  glEnableVertexAttribArray(6);
  glVertexAttribPointer(6, 3, GL_FLOAT, GL_FALSE, bstride, offset_of(offsetof(BakeVertex, pos)));
  glEnableVertexAttribArray(7);
  glVertexAttribPointer(7, 4, GL_FLOAT, GL_FALSE, bstride, offset_of(offsetof(BakeVertex, chart)));
  glEnableVertexAttribArray(8);
  glVertexAttribPointer(8, 2, GL_FLOAT, GL_FALSE, bstride, offset_of(offsetof(BakeVertex, atlas)));
  glBindVertexArray(0);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  check_gl("uploading the world");
}

void WorldGeometry::draw_triangles() const {
  glBindVertexArray(vao_.get());
  glDrawArrays(GL_TRIANGLES, 0, vertex_count_);
  glBindVertexArray(0);
}

void WorldGeometry::draw_depth(const gl::Program& depth_program, const Eigen::Matrix4d& clip_from_world,
                               const Eigen::Matrix4d& camera_from_world) const {
  glUseProgram(depth_program.get());
  set_mat4(depth_program.get(), "u_clip_from_world", clip_from_world);
  const Eigen::Vector4f z_row = camera_from_world.row(2).cast<float>().transpose();
  glUniform4fv(glGetUniformLocation(depth_program.get(), "u_camera_z_row"), 1, z_row.data());
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glDisable(GL_SCISSOR_TEST);
  draw_triangles();
}

double WorldGeometry::far_for(const Eigen::Vector3d& centre_W) const {
  double far_m = 1.0;
  for (int i = 0; i < 8; ++i)
    far_m = std::max(far_m, (bounds_.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)) - centre_W).norm());
  return far_m * 1.01 + 1.0;
}

} // namespace ave::app::render::detail
