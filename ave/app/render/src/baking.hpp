#pragma once
// Baked textures: the projectors painted into surface atlases (persistence). The pages are two
// texture arrays of page_size x page_size texels, one layer per page: RGBA8 colour (over-
// composited, newer on older) and R32I source index (-1: unpainted), into a list of
// (frame_id, time_ns) sources. Each surface (a building, the terrain) owns the rectangle of a
// page WorldGeometry laid out. Baking rasterises the surfaces in atlas space with the bake
// program, which runs the main pass's projector test for one projector at a time.
//
// Units: texels; times in ns. Ownership: owns the pages (allocated at the first bake or load),
// the source list and a framebuffer (move-only RAII). Not thread-safe; GL: the thread whose
// context is current.
#include "gl_objects.hpp"
#include "projector_slots.hpp"
#include "shader_program.hpp"
#include "world_geometry.hpp"

#include "ave/app/render/scene_renderer.hpp"

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace ave::app::render::detail {

class BakedTextures {
public:
  BakedTextures();  // creates the framebuffer only

  bool allocated() const { return static_cast<bool>(colour_); }
  // Binds the colour and index pages to their units (shader_program.hpp) for the main pass;
  // leaves unit 0 active.
  void bind_inputs() const;

  // Paints the projectors with time <= at_time (when given) and opacity > 0, oldest first, in
  // batches of max_projectors resident at once. Throws RenderError on GL failure.
  void bake(ProjectorSlots& projectors, const WorldGeometry& geometry, const ScenePrograms& programs,
            const BlendOptions& blend, std::optional<std::int64_t> at_time);
  // The surfaces with at least one painted texel, each with its own source list.
  std::vector<BakedSurface> export_surfaces(const WorldGeometry& geometry);
  // Loads saved surfaces (matched by OSM id) and returns how many had unknown ids. Throws
  // std::invalid_argument, loading nothing, when a surface's size or source index is wrong.
  std::size_t load_surfaces(const WorldGeometry& geometry, const std::vector<BakedSurface>& in);

private:
  void ensure_pages(const WorldGeometry& geometry);
  void attach_page(int page);
  void detach_page();
  std::int32_t source_index_of(std::int64_t frame_id, std::int64_t time_ns);

  gl::Framebuffer fbo_;                    // pages as targets, and read-backs
  gl::Texture colour_, index_;             // the pages; empty until the first bake or load
  std::vector<BakedSurface::Source> sources_;  // indices of index_ point here
};

} // namespace ave::app::render::detail
