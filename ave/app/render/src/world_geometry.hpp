#pragma once
// World geometry on the GPU: a WorldModel's buildings and terrain as one de-indexed triangle soup
// in one vertex buffer (buildings, then terrain), drawn with one call per pass. Flat-shaded meshes
// share few vertices anyway, and the per-triangle atlas charts of baked textures need their own.
// A second buffer carries each vertex's bake attributes (grown atlas triangle, its chart). The
// atlas layout of every surface, and the surfaces' placement in square pages, are fixed here, at
// upload; BakedTextures allocates and paints the pages.
//
// Units and frames: positions in metres in W (anchor-relative, float on the GPU; vertex layout
// and attribute locations in shader_program.hpp); atlas coordinates in page texels.
// Ownership: owns its vertex array and buffers (move-only RAII). Not thread-safe; GL: construct,
// draw and destroy on the thread whose context is current.
#include "atlas_layout.hpp"
#include "gl_objects.hpp"

#include "ave/world/model/world_model.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <vector>

namespace ave::app::render::detail {

// One surface (a building with at least one triangle, or the terrain) and its rectangle in the
// baked-texture pages.
struct AtlasSurface {
  std::optional<world::model::OsmId> building;  // nullopt: terrain
  int width = 0, height = 0;             // texels
  PagePlacement place;
};

class WorldGeometry {
public:
  // Uploads the world's meshes with atlas charts of `atlas_texel_size_m` (> 0) metres per texel.
  // Throws std::invalid_argument for an index out of range or a world too large for one buffer,
  // std::out_of_range for a vertex more than 100 km from the anchor, RenderError on GL failure.
  WorldGeometry(const world::model::WorldModel& world, double atlas_texel_size_m);

  // Draws every triangle with the program in use (its uniforms set by the caller).
  void draw_triangles() const;
  // Linear depth along a camera's optical axis (metres; row 2 of `camera_from_world`) into the
  // bound framebuffer's colour attachment, depth-tested (GL_LESS, depth written; blending,
  // culling and scissor off). Leaves `depth_program` in use.
  void draw_depth(const gl::Program& depth_program, const Eigen::Matrix4d& clip_from_world,
                  const Eigen::Matrix4d& camera_from_world) const;

  const Eigen::AlignedBox3d& bounds_W() const { return bounds_; }  // metres; a point at 0 when empty
  // A far-plane distance (metres) for a camera at `centre_W` that reaches the whole world.
  double far_for(const Eigen::Vector3d& centre_W) const;
  // Bumped when the geometry changes; depth maps remember it. The world is fixed for a
  // renderer's life, so it stays 1.
  std::uint64_t version() const { return version_; }

  const std::vector<AtlasSurface>& surfaces() const { return surfaces_; }  // buildings, then terrain
  int page_size() const { return page_size_; }    // texels per side of each square page
  int page_count() const { return page_count_; }  // 0 when there are no surfaces

private:
  Eigen::AlignedBox3d bounds_;
  gl::VertexArray vao_;
  gl::Buffer vbo_, bake_vbo_;
  GLsizei vertex_count_ = 0;
  std::uint64_t version_ = 1;
  std::vector<AtlasSurface> surfaces_;
  int page_size_ = 0, page_count_ = 0;
};

} // namespace ave::app::render::detail
