#pragma once
// Overlays drawn over the world: coloured polylines (1 px GL lines, or wide lines as screen-space
// bands, since a core context has no wide lines), pin and dot markers of constant size on screen,
// and the projectors' frusta handed in by the caller. Wide lines and markers are sprites
// (sprite.vert, see shader_program.hpp) pulled towards the eye by DrawOptions' depth bias.
//
// Units and frames: points in W, metres; sizes and offsets in pixels of the viewport (x right,
// y up). Ownership: owns the lines and markers it was given and its vertex arrays and buffers
// (move-only RAII; the buffers are refilled each draw). Not thread-safe; GL: the thread whose
// context is current.
#include "gl_objects.hpp"

#include "ave/app/render/scene_renderer.hpp"

#include <array>
#include <optional>
#include <vector>

namespace ave::app::render::detail {

class Overlays {
public:
  Overlays();  // creates the vertex arrays and buffers; throws RenderError on GL failure

  // Replace what is drawn; throw std::invalid_argument (and keep the old set) for a non-finite
  // point or a size out of range (see OverlayLine, OverlayMarker).
  void set_lines(std::vector<OverlayLine> lines);
  void set_markers(std::vector<OverlayMarker> markers);

  // Which depth-tested markers the world hides: a surface nearer than the (biased) point in all
  // of the 3x3 pixels around where it projects, read from the depth buffer of the bound
  // framebuffer (w x h pixels) right after the world is drawn, before any line. nullopt when the
  // depth cannot be read (then markers are depth-tested per pixel instead).
  std::optional<std::vector<bool>> hidden_markers(const Eigen::Matrix4d& clip_from_world, const ViewCamera& camera,
                                                  const DrawOptions& opt, int w, int h) const;
  // 1 px lines with `program` (ScenePrograms::lines): the `frusta` segments (drawn only when
  // opt.frusta, depth-tested) first, then the thin overlay lines (when opt.overlay).
  void draw_lines(const gl::Program& program, const Eigen::Matrix4d& clip_from_world, const DrawOptions& opt,
                  const std::vector<std::array<Eigen::Vector3d, 2>>& frusta);
  // Wide lines (outlines, then fills), depth-tested against the world per pixel, then markers
  // (farthest first, each outline then fill) over everything, those `hidden` left out, with
  // `program` (ScenePrograms::sprites). Nothing writes depth: what is drawn later covers what
  // was drawn earlier.
  void draw_sprites(const gl::Program& program, const Eigen::Matrix4d& clip_from_world, const ViewCamera& camera,
                    const DrawOptions& opt, int w, int h, const std::optional<std::vector<bool>>& hidden);

private:
  std::vector<OverlayLine> lines_;
  std::vector<OverlayMarker> markers_;
  gl::VertexArray line_vao_;
  gl::Buffer line_vbo_;
  gl::VertexArray sprite_vao_;
  gl::Buffer sprite_vbo_;
};

} // namespace ave::app::render::detail
