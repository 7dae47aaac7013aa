// The OpenGL 3.3 core scene renderer (see scene_renderer.hpp): the public class, the composition
// of its parts, and the orchestration of a frame. Each concern with its own GL state is a class
// of its own, with its design notes in its header:
// - shader_program: the programs, built from the embedded GLSL of ../shaders/;
// - world_geometry: the world as one triangle soup in one buffer, and the surfaces' atlas layout;
// - projector_slots: the live projectors, their images and depth maps in GPU slots, the block of
//   per-projector parameters;
// - overlays: lines, markers and frusta over the world;
// - baking: the baked texture pages, painted from the projectors, exported and loaded.
//
// Projective texturing is done per fragment in the main pass, for all live projectors at once:
// images in one sampler2DArray, depth maps (linear depth along each projector's axis, R32F) in
// another, per-projector parameters in one uniform block. Projectors whose frustum misses the
// view are culled on the CPU; in the shader each projector is rejected by cheap tests (behind,
// outside the frustum, back-facing) before any texture is fetched.
#include "ave/app/render/scene_renderer.hpp"

#include "baking.hpp"
#include "camera_math.hpp"
#include "gl_objects.hpp"
#include "gl_util.hpp"
#include "overlays.hpp"
#include "projector_slots.hpp"
#include "shader_program.hpp"
#include "world_geometry.hpp"

#include "ave/app/render/gl_context.hpp"

#include <epoxy/gl.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace ave::app::render {
namespace {

using detail::check_gl;
using detail::FramebufferScope;

void validate_intrinsics(const world::camera::CameraIntrinsics& k, const char* what) {
  if (k.width_px <= 0 || k.height_px <= 0 || !(k.fx_px > 0) || !(k.fy_px > 0) || !std::isfinite(k.cx_px) ||
      !std::isfinite(k.cy_px) || !std::isfinite(k.k1) || !std::isfinite(k.k2))
    throw std::invalid_argument(fmt::format("{}: invalid intrinsics ({}x{} px, fx {}, fy {})", what, k.width_px,
                                            k.height_px, k.fx_px, k.fy_px));
}
void validate_pose(const world::camera::CameraPose& p, const char* what) {
  if (!p.p_W_m.allFinite() || !p.q_W_C.coeffs().allFinite() || std::abs(p.q_W_C.norm() - 1.0) > 1e-3)
    throw std::invalid_argument(fmt::format("{}: invalid pose (non-finite or non-unit quaternion)", what));
}
void validate_blend(const BlendOptions& b) {
  if (!(b.recency_half_life_s > 0) || !(b.angle_power >= 0) || !(b.resolution_power >= 0))
    throw std::invalid_argument("BlendOptions: recency_half_life_s must be > 0, powers >= 0");
}

// The options, once checked, and the context: run before any GL object is made, so a bad option
// throws std::invalid_argument before a missing context throws RenderError.
const RendererOptions& checked_for_construction(const RendererOptions& options) {
  if (options.max_projectors < 1 || options.max_projectors > detail::max_supported_projectors)
    throw std::invalid_argument(
        fmt::format("RendererOptions.max_projectors must be in [1, {}]", detail::max_supported_projectors));
  if (options.max_projectors_per_fragment < 0)
    throw std::invalid_argument("RendererOptions.max_projectors_per_fragment must be >= 0");
  if (options.depth_map_size_px < 16 || options.depth_map_size_px > 8192)
    throw std::invalid_argument("RendererOptions.depth_map_size_px must be in [16, 8192]");
  if (options.projector_image_max_side_px < 16 || options.projector_image_max_side_px > 16384)
    throw std::invalid_argument("RendererOptions.projector_image_max_side_px must be in [16, 16384]");
  if (!(options.atlas_texel_size_m > 0) || !std::isfinite(options.atlas_texel_size_m))
    throw std::invalid_argument("RendererOptions.atlas_texel_size_m must be > 0");
  validate_blend(options.blend);
  if (glGetString(GL_VERSION) == nullptr) throw RenderError("SceneRenderer: no current OpenGL context");
  GLint max_layers = 0;
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
  if (max_layers < options.max_projectors) throw RenderError("SceneRenderer: too few texture array layers");
  while (glGetError() != GL_NO_ERROR) {
  }  // errors left by the caller are not ours
  return options;
}

} // namespace

struct SceneRenderer::Impl {
  // A colour + depth render target of one size, reused while the size stays. (A member type, not
  // one of the anonymous namespace: GCC's -Wsubobject-linkage flags that in unity batches.)
  struct OffscreenTarget {
    int width = 0, height = 0;
    GLenum colour_format = GL_RGBA8;
    gl::Framebuffer fbo;
    gl::Renderbuffer colour, depth;

    void ensure(int w, int h, GLenum format) {
      if (fbo && w == width && h == height && format == colour_format) return;
      fbo = gl::make_framebuffer();
      colour = gl::make_renderbuffer();
      depth = gl::make_renderbuffer();
      glBindRenderbuffer(GL_RENDERBUFFER, colour.get());
      glRenderbufferStorage(GL_RENDERBUFFER, format, w, h);
      glBindRenderbuffer(GL_RENDERBUFFER, depth.get());
      glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
      glBindFramebuffer(GL_FRAMEBUFFER, fbo.get());
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour.get());
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth.get());
      if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw RenderError(fmt::format("offscreen framebuffer {}x{} incomplete", w, h));
      width = w, height = h, colour_format = format;
    }
  };

  // Made in this order (programs first: a shader error throws before any upload) and destroyed
  // in reverse, all while the caller's context is current.
  RendererOptions options;  // blend may change (set_blend); the rest is fixed
  detail::ScenePrograms programs;
  detail::ProjectorSlots projectors;
  detail::Overlays overlays;
  detail::WorldGeometry geometry;
  detail::BakedTextures baked;
  OffscreenTarget image_target, depth_target;  // render_image, render_depth_m

  Impl(const world::model::WorldModel& world, const RendererOptions& o)
      : options(o),
        programs(o.max_projectors),
        projectors(o),
        overlays(),
        geometry(world, o.atlas_texel_size_m),
        baked() {}

  // ---- the main pass ----------------------------------------------------------------------
  void draw(const ViewCamera& camera, const DrawOptions& opt, int w, int h) {
    validate_intrinsics(camera.intrinsics, "draw: view camera");
    validate_pose(camera.pose, "draw: view camera");
    if (w <= 0 || h <= 0) throw std::invalid_argument("draw: viewport must be at least 1x1 px");
    if (!(camera.near_m > 0) || !(camera.far_m > camera.near_m))
      throw std::invalid_argument("draw: need 0 < near_m < far_m");
    const Eigen::Matrix4d clip_from_world =
        detail::clip_from_camera(detail::pinhole_extents(camera.intrinsics), camera.near_m, camera.far_m) *
        detail::camera_from_world(camera.pose);
    std::vector<detail::ProjectorSlots::Entry*> active;
    if (opt.projectors) {
      active = projectors.select(opt.at_time_ns, &clip_from_world, geometry);
      if (!active.empty()) projectors.make_resident(active, geometry, programs.depth);  // may render depth maps
    }
    glViewport(0, 0, w, h);
    glDisable(GL_SCISSOR_TEST);
    glDisable(GL_CULL_FACE);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glClearColor(opt.clear_rgba[0], opt.clear_rgba[1], opt.clear_rgba[2], opt.clear_rgba[3]);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

    // Depth pre-pass: the expensive shading (projectors) then runs once per pixel, for the visible
    // surface only, instead of for every surface drawn before the nearest one.
    glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    geometry.draw_depth(programs.depth, clip_from_world, detail::camera_from_world(camera.pose));
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_FALSE);

    const GLuint p = programs.world.get();
    glUseProgram(p);
    detail::set_mat4(p, "u_clip_from_world", clip_from_world);
    const int style = opt.style == SurfaceStyle::osm_colours ? 0 : opt.style == SurfaceStyle::procedural_facades ? 1 : 2;
    glUniform1i(glGetUniformLocation(p, "u_style"), style);
    glUniform1i(glGetUniformLocation(p, "u_lighting"), opt.lighting ? 1 : 0);
    glUniform1i(glGetUniformLocation(p, "u_use_baked"), opt.baked_textures && baked.allocated() ? 1 : 0);
    glUniform1i(glGetUniformLocation(p, "u_projector_count"), static_cast<GLint>(active.size()));
    projectors.set_blend_uniforms(p, options.blend);
    if (!active.empty()) projectors.upload_block(active, projectors.newest_time(opt.at_time_ns).value_or(0), options.blend);
    projectors.bind_inputs();
    baked.bind_inputs();
    geometry.draw_triangles();
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
    detail::unbind_world_inputs();
    const std::optional<std::vector<bool>> hidden = overlays.hidden_markers(clip_from_world, camera, opt, w, h);
    overlays.draw_lines(programs.lines, clip_from_world, opt,
                        opt.frusta ? projectors.frustum_segments(opt.at_time_ns, opt.frustum_length_m)
                                   : std::vector<std::array<Eigen::Vector3d, 2>>{});
    overlays.draw_sprites(programs.sprites, clip_from_world, camera, opt, w, h, hidden);
    glUseProgram(0);
    check_gl("drawing the scene");
  }
};

// ---- public API ---------------------------------------------------------------------------

SceneRenderer::SceneRenderer(const world::model::WorldModel& world, const RendererOptions& options)
    : impl_(std::make_unique<Impl>(world, checked_for_construction(options))) {}

SceneRenderer::SceneRenderer(SceneRenderer&&) noexcept = default;
SceneRenderer& SceneRenderer::operator=(SceneRenderer&&) noexcept = default;
SceneRenderer::~SceneRenderer() = default;

void SceneRenderer::set_projector(Projector projector) {
  validate_intrinsics(projector.intrinsics, "set_projector");
  validate_pose(projector.pose, "set_projector");
  if (projector.image.empty() ||
      projector.image.rgba.size() != static_cast<std::size_t>(projector.image.width_px) * projector.image.height_px * 4)
    throw std::invalid_argument(fmt::format("set_projector: frame {} has no (or an inconsistent) image", projector.frame_id));
  if (!std::isfinite(projector.opacity)) throw std::invalid_argument("set_projector: opacity must be finite");
  projector.opacity = std::clamp(projector.opacity, 0.0f, 1.0f);
  projector.image = downsample_to(projector.image, impl_->options.projector_image_max_side_px);
  impl_->projectors.set(std::move(projector));
}

void SceneRenderer::set_projector_opacity(std::int64_t frame_id, float opacity) {
  impl_->projectors.set_opacity(frame_id, opacity);
}

void SceneRenderer::remove_projector(std::int64_t frame_id) { impl_->projectors.remove(frame_id); }

void SceneRenderer::clear_projectors() { impl_->projectors.clear(); }

std::vector<std::int64_t> SceneRenderer::projector_ids() const { return impl_->projectors.ids(); }

std::uint64_t SceneRenderer::depth_map_renders() const { return impl_->projectors.depth_map_renders(); }

void SceneRenderer::set_blend(const BlendOptions& blend) {
  validate_blend(blend);
  impl_->options.blend = blend;
}

void SceneRenderer::set_overlay_lines(std::vector<OverlayLine> lines) { impl_->overlays.set_lines(std::move(lines)); }

void SceneRenderer::set_overlay_markers(std::vector<OverlayMarker> markers) {
  impl_->overlays.set_markers(std::move(markers));
}

void SceneRenderer::draw(const ViewCamera& camera, const DrawOptions& options, int viewport_w_px, int viewport_h_px) {
  impl_->draw(camera, options, viewport_w_px, viewport_h_px);
}

Rgba8Image SceneRenderer::render_image(const ViewCamera& camera, const DrawOptions& options) {
  validate_intrinsics(camera.intrinsics, "render_image");
  const int w = camera.intrinsics.width_px, h = camera.intrinsics.height_px;
  FramebufferScope scope;
  impl_->image_target.ensure(w, h, GL_RGBA8);
  glBindFramebuffer(GL_FRAMEBUFFER, impl_->image_target.fbo.get());
  impl_->draw(camera, options, w, h);
  glBindFramebuffer(GL_FRAMEBUFFER, impl_->image_target.fbo.get());
  Rgba8Image out(w, h);
  std::vector<std::uint8_t> rows(out.rgba.size());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  check_gl("reading the rendered image");
  const std::size_t row_bytes = static_cast<std::size_t>(w) * 4;
  for (int y = 0; y < h; ++y)  // GL's first row is the bottom one
    std::memcpy(out.pixel(0, y), rows.data() + static_cast<std::size_t>(h - 1 - y) * row_bytes, row_bytes);
  return out;
}

std::vector<float> SceneRenderer::render_depth_m(const ViewCamera& camera) {
  validate_intrinsics(camera.intrinsics, "render_depth_m");
  validate_pose(camera.pose, "render_depth_m");
  if (!(camera.near_m > 0) || !(camera.far_m > camera.near_m))
    throw std::invalid_argument("render_depth_m: need 0 < near_m < far_m");
  const int w = camera.intrinsics.width_px, h = camera.intrinsics.height_px;
  FramebufferScope scope;
  impl_->depth_target.ensure(w, h, GL_R32F);
  glBindFramebuffer(GL_FRAMEBUFFER, impl_->depth_target.fbo.get());
  glViewport(0, 0, w, h);
  const float inf[4] = {std::numeric_limits<float>::infinity(), 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, inf);
  glClearDepth(1.0);
  glClear(GL_DEPTH_BUFFER_BIT);
  const Eigen::Matrix4d c_w = detail::camera_from_world(camera.pose);
  impl_->geometry.draw_depth(
      impl_->programs.depth,
      detail::clip_from_camera(detail::pinhole_extents(camera.intrinsics), camera.near_m, camera.far_m) * c_w, c_w);
  std::vector<float> rows(static_cast<std::size_t>(w) * h);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, w, h, GL_RED, GL_FLOAT, rows.data());
  glUseProgram(0);
  check_gl("reading the depth image");
  std::vector<float> out(rows.size());
  for (int y = 0; y < h; ++y)
    std::memcpy(out.data() + static_cast<std::size_t>(y) * w, rows.data() + static_cast<std::size_t>(h - 1 - y) * w,
                static_cast<std::size_t>(w) * sizeof(float));
  return out;
}

void SceneRenderer::bake_projectors(std::optional<std::int64_t> at_time_ns) {
  impl_->baked.bake(impl_->projectors, impl_->geometry, impl_->programs, impl_->options.blend, at_time_ns);
}

std::vector<BakedSurface> SceneRenderer::baked_surfaces() const {
  return impl_->baked.export_surfaces(impl_->geometry);
}

std::size_t SceneRenderer::load_baked_surfaces(const std::vector<BakedSurface>& surfaces) {
  return impl_->baked.load_surfaces(impl_->geometry, surfaces);
}

Eigen::AlignedBox3d SceneRenderer::world_bounds_W() const { return impl_->geometry.bounds_W(); }

} // namespace ave::app::render
