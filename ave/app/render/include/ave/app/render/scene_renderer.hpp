#pragma once
// The world (buildings, terrain) drawn with OpenGL 3.3 core, with posed photos projected onto the
// surfaces their cameras saw. Needs a current GL context (OffscreenContext or the viewer's window)
// on the calling thread for its whole life; it is not thread-safe.
//
// Frames: everything is in the world frame W (CONVENTIONS.md); the GL camera (x right, y up,
// looking down -z) exists only inside the implementation. Positions go to the GPU relative to
// the world's anchor in single precision (ave::base::geo float offsets).
#include "ave/app/render/image.hpp"
#include "ave/world/camera/camera_model.hpp"
#include "ave/world/model/world_model.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

namespace ave::app::render {

// A camera to draw from. The image size is intrinsics.width_px x height_px.
struct ViewCamera {
  world::camera::CameraIntrinsics intrinsics;  // distortion is ignored when drawing the view itself
  world::camera::CameraPose pose;              // T_W_C
  double near_m = 0.5;                 // > 0
  double far_m = 20000.0;              // > near_m
};

// A posed image projected onto the world. Its identity is frame_id (the store's frame id, or any
// caller-chosen id); baked texels remember it and time_ns.
struct Projector {
  std::int64_t frame_id = 0;
  std::int64_t time_ns = 0;            // capture time (one clock for all projectors: UTC or session)
  world::camera::CameraIntrinsics intrinsics;  // for `image` as given; lens distortion is honoured
  world::camera::CameraPose pose;              // T_W_C
  Rgba8Image image;                    // may be downsampled by the renderer (RendererOptions)
  float opacity = 1.0f;                // [0, 1]
};

// How overlapping projectors are mixed on a surface point (all terms multiply):
// recency 2^(-(t_newest - t)/half_life), viewing angle cos(angle between the surface normal and
// the ray to the projector)^angle_power, resolution (projector pixels per metre on the surface,
// relative to the best projector there)^resolution_power, and the projector's opacity.
struct BlendOptions {
  double recency_half_life_s = 60.0;  // > 0
  double angle_power = 2.0;           // >= 0
  double resolution_power = 1.0;      // >= 0
};

enum class SurfaceStyle {
  osm_colours,         // building:colour / roof:colour where tagged, defaults otherwise; terrain green-grey
  procedural_facades,  // the synthetic camera's deterministic facade and ground textures (known truth)
  plain                // untextured light grey, for projection tests
};

struct DrawOptions {
  SurfaceStyle style = SurfaceStyle::osm_colours;
  bool lighting = true;           // directional sun + ambient; off gives the surface colour exactly
  bool projectors = true;         // apply projective texturing from the projector set
  bool baked_textures = true;     // draw baked textures (persistence) under live projectors
  bool frusta = false;            // draw each projector's frustum as lines
  double frustum_length_m = 10.0;
  // Timeline: only projectors with time_ns <= this take part (nullopt: all).
  std::optional<std::int64_t> at_time_ns;
  bool overlay = true;  // draw the overlay lines and markers (set_overlay_lines / set_overlay_markers)
  // Wide lines and markers are drawn as if nearer the eye by this much plus this fraction of
  // their distance: a depth bias that keeps them out of the surface they lie on (24-bit depth
  // loses centimetres at a few hundred metres) without moving them on screen.
  double overlay_depth_bias_m = 0.2;
  double overlay_depth_bias_fraction = 0.004;
  std::array<float, 4> clear_rgba{0.62f, 0.74f, 0.86f, 1.0f};  // sky
};

struct RendererOptions {
  // Live projectors drawn per frame (the most recent win), in [1, 64]. The GPU keeps images and
  // depth maps of this many projectors; one evicted to make room renders its depth map again
  // when it returns.
  int max_projectors = 32;
  // Per fragment, stop after this many projectors (newest first) have contributed; 0: no limit
  // (the exact blend of BlendOptions). A limit bounds the cost where many projectors overlap
  // (software rendering) at the price of ignoring the oldest ones there.
  int max_projectors_per_fragment = 0;
  int depth_map_size_px = 1024;        // longer side of each projector's depth map
  int projector_image_max_side_px = 2048;  // images are downsampled to this on upload
  double atlas_texel_size_m = 0.25;    // baked texture resolution on surfaces
  BlendOptions blend;
};

// A coloured world-space polyline (camera paths, tracks), drawn over the world.
struct OverlayLine {
  std::vector<Eigen::Vector3d> points_W_m;
  std::array<float, 4> rgba{1, 1, 0, 1};
  bool depth_tested = true;
  // Wider than 1 px: a band this wide on screen (quads, since a core context has no wide lines)
  // with square joints, depth-biased towards the eye like markers (DrawOptions) so a line lying
  // on the terrain stays visible; 1 px: plain GL lines.
  float width_px = 1.0f;
  float outline_px = 0.0f;  // wide lines: a dark border this wide on each side, so they read on any surface
};

// A pin at a point of the world, of constant size on screen: a stem `stem_px` tall going up the
// screen from the point, topped by a diamond `size_px` across (its centre `stem_px + size_px / 2`
// above the point), with a dark outline `outline_px` wide; or (shape dot) the diamond alone,
// centred on the point (a track's sightings). Markers are drawn after all lines,
// farthest first, over everything; a depth-tested one is left out when the world hides its point
// (at the pixels around where the point projects, with DrawOptions' depth bias), so a marker
// behind a building is not drawn and one in a street is drawn whole, even where its diamond
// overlaps a nearer roof.
struct OverlayMarker {
  enum class Shape { pin, dot };
  Eigen::Vector3d p_W_m = Eigen::Vector3d::Zero();
  Shape shape = Shape::pin;
  std::array<float, 4> rgba{1, 0, 1, 1};
  float size_px = 16.0f;  // > 0
  float stem_px = 10.0f;  // >= 0
  float outline_px = 2.0f;  // >= 0
  bool depth_tested = true;
};

// Baked textures of one surface (a building keyed by its OSM id, or the terrain): the blended
// colour and, per texel, the index into `sources` of the frame that painted it (-1: none).
// The atlas layout (and so each surface's size) is a deterministic function of the world's meshes
// and RendererOptions::atlas_texel_size_m: one chart per triangle; row r of `colour` is atlas row
// r. Texels that no projector painted are transparent black with source_index -1.
struct BakedSurface {
  std::optional<world::model::OsmId> building;  // nullopt: terrain
  Rgba8Image colour;
  std::vector<std::int32_t> source_index;  // width*height, row-major
  struct Source {
    std::int64_t frame_id = 0;
    std::int64_t time_ns = 0;
  };
  std::vector<Source> sources;
};

class SceneRenderer {
public:
  // Uploads the world's meshes; throws RenderError on GL failure (shader compile errors name
  // the shader), std::invalid_argument for invalid options, std::out_of_range for a vertex more
  // than 100 km from the anchor (where float positions would lose millimetres).
  explicit SceneRenderer(const world::model::WorldModel& world, const RendererOptions& options = {});
  SceneRenderer(SceneRenderer&&) noexcept;
  SceneRenderer& operator=(SceneRenderer&&) noexcept;
  ~SceneRenderer();

  // Projectors. set_projector adds or replaces (by frame_id); its depth map is re-rendered only
  // when its pose or intrinsics changed (or the geometry did), never per drawn frame.
  void set_projector(Projector projector);
  void set_projector_opacity(std::int64_t frame_id, float opacity);
  void remove_projector(std::int64_t frame_id);
  void clear_projectors();
  std::vector<std::int64_t> projector_ids() const;  // ascending
  std::uint64_t depth_map_renders() const;          // total depth-map passes so far (cache test)
  void set_blend(const BlendOptions& blend);

  // Replace what is drawn over the world (tracks, paths). Throw std::invalid_argument for a
  // non-finite point or a size out of range.
  void set_overlay_lines(std::vector<OverlayLine> lines);
  void set_overlay_markers(std::vector<OverlayMarker> markers);

  // Draws into the currently bound framebuffer (viewport_w x viewport_h pixels), clearing it. The
  // camera's image rectangle fills the viewport. Leaves depth test on, blending, culling and
  // scissor off, and the caller's framebuffer bindings and viewport as they were set for it.
  // New projectors' images are uploaded and stale depth maps rendered here, when first needed.
  void draw(const ViewCamera& camera, const DrawOptions& options, int viewport_w_px, int viewport_h_px);
  // Renders offscreen at the camera's image size and reads it back (top row first).
  Rgba8Image render_image(const ViewCamera& camera, const DrawOptions& options);
  // Linear depth (metres along the optical axis) of the same view; +inf where nothing was hit.
  std::vector<float> render_depth_m(const ViewCamera& camera);

  // Persistence: paints the current projectors (those with time <= at_time_ns when given), in
  // time order so newer images replace older ones where they overlap, into the baked textures.
  void bake_projectors(std::optional<std::int64_t> at_time_ns = std::nullopt);
  std::vector<BakedSurface> baked_surfaces() const;  // only surfaces with at least one painted texel
  // Restores baked textures saved earlier for this same world (matched by OSM id; unknown ids are
  // skipped and counted). Throws std::invalid_argument when a surface's size does not match.
  // Returns the number of surfaces skipped (unknown ids); nothing is loaded when one throws.
  std::size_t load_baked_surfaces(const std::vector<BakedSurface>& surfaces);

  Eigen::AlignedBox3d world_bounds_W() const;  // of buildings and terrain, metres

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A viewpoint that shows the whole box: looking down at `pitch_deg` (negative: down) from the
// direction yaw_grid_deg (clockwise from grid north), centred on the box; used by "fit the area" and by headless snapshots.
// yaw_grid_deg is the azimuth of the optical axis (the camera looks towards it); the box's
// bounding sphere fits the narrower field of view. Throws std::invalid_argument for an empty box.
ViewCamera fit_view(const Eigen::AlignedBox3d& bounds_W, int width_px, int height_px, double hfov_deg = 60.0,
                    double pitch_deg = -35.0, double yaw_grid_deg = 30.0);

} // namespace ave::app::render
