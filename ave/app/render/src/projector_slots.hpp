#pragma once
// Projector slots: the live projectors (posed photos) and the GPU copies the main pass and the
// bake sample. GPU "slots" (layers of two texture arrays: images RGBA8, depth maps R32F) hold the
// images and depth maps of up to max_projectors projectors; per-projector parameters go in one
// std140 uniform block ("Projectors", world.frag). A slot remembers which image version and which
// pose/intrinsics (and geometry) version it holds, so a depth map is rendered only when its
// projector's pose or intrinsics change, or when a projector evicted to make room returns.
//
// Units and frames: poses T_W_C and positions in W, metres; depth maps hold linear depth along
// each projector's optical axis (metres) over its undistorted extents (x/z, y/z); times in ns.
// Ownership: owns the entries (projectors with their images) and the arrays, uniform buffer and
// framebuffer (move-only RAII); pointers to entries that it hands out stay valid until that
// entry is removed (remove, clear). Not thread-safe; GL: the thread whose context is
// current.
#include "camera_math.hpp"
#include "gl_objects.hpp"
#include "world_geometry.hpp"

#include "ave/app/render/scene_renderer.hpp"

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <vector>

namespace ave::app::render::detail {

// The largest RendererOptions::max_projectors: the uniform block (144 B per projector) stays under
// 16 KiB, GL's minimum for a block.
inline constexpr int max_supported_projectors = 64;

class ProjectorSlots {
public:
  struct Entry {
    Projector projector;  // image downsampled to projector_image_max_side_px
    std::uint64_t image_version = 0;
    std::uint64_t camera_version = 0;  // pose + intrinsics
    TangentExtents extents;            // of its depth map
    int depth_w = 0, depth_h = 0;      // depth-map texels used in its layer
    int slot = -1;                     // layer in the arrays; -1: not resident
  };

  // Uses max_projectors, max_projectors_per_fragment and depth_map_size_px of `options` (valid,
  // see SceneRenderer); creates the uniform buffer and a framebuffer, the arrays come later.
  explicit ProjectorSlots(const RendererOptions& options);

  // Adds or replaces by frame_id a projector already validated, clamped and downsampled. Its
  // depth map goes stale only when its pose or intrinsics changed.
  void set(Projector projector);
  // Unknown ids are ignored; throws std::invalid_argument for a non-finite opacity.
  void set_opacity(std::int64_t frame_id, float opacity);
  void remove(std::int64_t frame_id);  // unknown ids are ignored
  void clear();
  std::vector<std::int64_t> ids() const;  // ascending
  std::uint64_t depth_map_renders() const { return depth_renders_; }
  int max_projectors() const { return max_projectors_; }

  // Projectors that take part in a view: time <= at_time (when given), opacity > 0, and when
  // `view_clip_from_world` is given, a frustum not wholly outside it; the most recent
  // max_projectors of them, newest first.
  std::vector<Entry*> select(std::optional<std::int64_t> at_time, const Eigen::Matrix4d* view_clip_from_world,
                             const WorldGeometry& geometry);
  // All projectors with time <= at_time (when given) and opacity > 0, oldest first (bake order).
  std::vector<Entry*> bake_order(std::optional<std::int64_t> at_time);
  // The newest capture time among projectors with time <= at_time, any opacity.
  std::optional<std::int64_t> newest_time(std::optional<std::int64_t> at_time) const;
  // Each projector's frustum as line segments (W, metres): apex to the image corners at
  // `length_m` along the axis, and the corners' rectangle; those with time <= at_time.
  std::vector<std::array<Eigen::Vector3d, 2>> frustum_segments(std::optional<std::int64_t> at_time,
                                                               double length_m) const;

  // Gives every entry of `active` (at most max_projectors) a slot holding its current image and
  // depth map; renders depth maps (with `depth_program`, into its own framebuffer, restoring the
  // caller's) only where the slot's is stale. Throws RenderError on GL failure.
  void make_resident(const std::vector<Entry*>& active, const WorldGeometry& geometry,
                     const gl::Program& depth_program);
  // Fills the uniform block with `active` (resident) projectors; recency relative to newest_ns.
  void upload_block(const std::vector<Entry*>& active, std::int64_t newest_ns, const BlendOptions& blend);
  // The blend uniforms of the world or bake program `program`, which is in use.
  void set_blend_uniforms(GLuint program, const BlendOptions& blend) const;
  // Binds the image and depth arrays to their units and the uniform buffer to its binding
  // (shader_program.hpp); leaves unit 0 active.
  void bind_inputs() const;

private:
  struct Slot {
    std::int64_t frame_id = 0;
    bool used = false;
    std::uint64_t image_version = 0, camera_version = 0, geometry_version = 0;
    std::uint64_t last_used = 0;
  };

  std::size_t ubo_bytes() const;
  void grow_arrays(int capacity, int w, int h);
  void ensure_depth_map_depth();
  void render_depth_map(const Entry& e, const WorldGeometry& geometry, const gl::Program& depth_program);

  int max_projectors_ = 1, max_per_fragment_ = 0, depth_map_size_px_ = 1024;
  std::map<std::int64_t, Entry> entries_;
  std::uint64_t next_version_ = 1;
  std::uint64_t depth_renders_ = 0;
  std::vector<Slot> slots_;
  gl::Texture image_array_, depth_array_;
  int image_layer_w_ = 0, image_layer_h_ = 0;  // texels of every image layer
  std::uint64_t frame_counter_ = 0;            // make_resident calls, for least-recently-used eviction
  gl::Buffer ubo_;
  gl::Framebuffer fbo_;               // depth maps, and layer copies when the arrays grow
  gl::Renderbuffer depth_map_depth_;  // depth buffer of depth-map passes
  int depth_map_depth_side_ = 0;
};

} // namespace ave::app::render::detail
