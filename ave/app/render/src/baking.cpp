// Baked textures (see baking.hpp).
#include "baking.hpp"

#include "gl_util.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

namespace ave::app::render::detail {

BakedTextures::BakedTextures() {
  fbo_ = gl::make_framebuffer();
  check_gl("creating the bake framebuffer");
}

void BakedTextures::bind_inputs() const {
  glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit_baked_colour));
  glBindTexture(GL_TEXTURE_2D_ARRAY, colour_.get());
  glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit_baked_index));
  glBindTexture(GL_TEXTURE_2D_ARRAY, index_.get());
  glActiveTexture(GL_TEXTURE0);
}

void BakedTextures::ensure_pages(const WorldGeometry& geometry) {
  const int page_size = geometry.page_size(), page_count = geometry.page_count();
  if (colour_ || page_count == 0) return;
  FramebufferScope scope;
  colour_ = gl::make_texture();
  index_ = gl::make_texture();
  for (auto [tex, internal, format, type] :
       {std::tuple{colour_.get(), GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE},
        std::tuple{index_.get(), GL_R32I, GL_RED_INTEGER, GL_INT}}) {
    glBindTexture(GL_TEXTURE_2D_ARRAY, tex);
    glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, internal, page_size, page_size, page_count, 0, static_cast<GLenum>(format),
                 static_cast<GLenum>(type), nullptr);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAX_LEVEL, 0);
  }
  glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.get());
  for (int page = 0; page < page_count; ++page) {
    attach_page(page);
    const float zero[4] = {0, 0, 0, 0};
    const GLint none[4] = {-1, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, zero);
    glClearBufferiv(GL_COLOR, 1, none);
  }
  detach_page();
  check_gl("allocating baked texture pages");
}

// On the bound framebuffer (fbo_): page `page` of both arrays as colour 0 and 1, no depth.
void BakedTextures::attach_page(int page) {
  glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, colour_.get(), 0, page);
  glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, index_.get(), 0, page);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, 0);
  const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glDrawBuffers(2, buffers);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw RenderError("baked texture framebuffer incomplete");
}

void BakedTextures::detach_page() {
  glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, 0, 0, 0);
  glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, 0, 0, 0);
  const GLenum buffers[] = {GL_COLOR_ATTACHMENT0};
  glDrawBuffers(1, buffers);
}

std::int32_t BakedTextures::source_index_of(std::int64_t frame_id, std::int64_t time_ns) {
  for (std::size_t i = 0; i < sources_.size(); ++i)
    if (sources_[i].frame_id == frame_id && sources_[i].time_ns == time_ns) return static_cast<std::int32_t>(i);
  sources_.push_back({frame_id, time_ns});
  return static_cast<std::int32_t>(sources_.size() - 1);
}

void BakedTextures::bake(ProjectorSlots& projectors, const WorldGeometry& geometry, const ScenePrograms& programs,
                         const BlendOptions& blend, std::optional<std::int64_t> at_time) {
  const int page_size = geometry.page_size(), page_count = geometry.page_count();
  if (page_count == 0) return;
  // Everything that passes the time filter is baked, not only the most recent max_projectors:
  // oldest first, in batches that fit the slots.
  const std::vector<ProjectorSlots::Entry*> order = projectors.bake_order(at_time);
  if (order.empty()) return;
  ensure_pages(geometry);
  FramebufferScope scope;
  const std::size_t batch = static_cast<std::size_t>(projectors.max_projectors());
  for (std::size_t start = 0; start < order.size(); start += batch) {
    std::vector<ProjectorSlots::Entry*> group(
        order.begin() + static_cast<std::ptrdiff_t>(start),
        order.begin() + static_cast<std::ptrdiff_t>(std::min(order.size(), start + batch)));
    projectors.make_resident(group, geometry, programs.depth);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_.get());
    glViewport(0, 0, page_size, page_size);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_CULL_FACE);
    glDisable(GL_SCISSOR_TEST);
    glEnable(GL_BLEND);
    // Newer images replace older ones (over-compositing in time order); integer attachments are
    // never blended, so the source index is simply overwritten.
    glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    const GLuint p = programs.bake.get();
    glUseProgram(p);
    glUniform1f(glGetUniformLocation(p, "u_page_size"), static_cast<float>(page_size));
    glUniform1i(glGetUniformLocation(p, "u_projector_count"), 1);
    projectors.set_blend_uniforms(p, blend);
    for (ProjectorSlots::Entry* e : group) {
      projectors.upload_block({e}, e->projector.time_ns, blend);
      glUniform1i(glGetUniformLocation(p, "u_source_index"), source_index_of(e->projector.frame_id, e->projector.time_ns));
      projectors.bind_inputs();
      // The pages are the target here, not a source.
      glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit_baked_colour));
      glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
      glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit_baked_index));
      glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
      glActiveTexture(GL_TEXTURE0);
      for (int page = 0; page < page_count; ++page) {
        attach_page(page);
        glUniform1i(glGetUniformLocation(p, "u_page"), page);
        geometry.draw_triangles();
      }
    }
    detach_page();
    glDisable(GL_BLEND);
    unbind_world_inputs();
    glUseProgram(0);
  }
  check_gl("baking projectors");
}

std::vector<BakedSurface> BakedTextures::export_surfaces(const WorldGeometry& geometry) {
  std::vector<BakedSurface> out;
  if (!colour_) return out;
  FramebufferScope scope;
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.get());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  for (const AtlasSurface& s : geometry.surfaces()) {
    attach_page(s.place.page);
    std::vector<std::int32_t> global(static_cast<std::size_t>(s.width) * s.height);
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glReadPixels(s.place.x, s.place.y, s.width, s.height, GL_RED_INTEGER, GL_INT, global.data());
    if (std::none_of(global.begin(), global.end(), [](std::int32_t v) { return v >= 0; })) continue;
    BakedSurface b;
    b.building = s.building;
    b.colour = Rgba8Image(s.width, s.height);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(s.place.x, s.place.y, s.width, s.height, GL_RGBA, GL_UNSIGNED_BYTE, b.colour.rgba.data());
    // Per-surface source list: the global indices this surface uses, in first-use order.
    std::map<std::int32_t, std::int32_t> remap;
    b.source_index.resize(global.size());
    for (std::size_t i = 0; i < global.size(); ++i) {
      const std::int32_t g = global[i];
      if (g < 0 || static_cast<std::size_t>(g) >= sources_.size()) {
        b.source_index[i] = -1;
        continue;
      }
      auto [it, inserted] = remap.emplace(g, static_cast<std::int32_t>(b.sources.size()));
      if (inserted) b.sources.push_back(sources_[static_cast<std::size_t>(g)]);
      b.source_index[i] = it->second;
    }
    out.push_back(std::move(b));
  }
  detach_page();
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  check_gl("reading baked textures");
  return out;
}

std::size_t BakedTextures::load_surfaces(const WorldGeometry& geometry, const std::vector<BakedSurface>& in) {
  // Validate everything first, so a bad surface leaves the textures as they were.
  const std::vector<AtlasSurface>& surfaces = geometry.surfaces();
  std::vector<const AtlasSurface*> target(in.size(), nullptr);
  std::size_t skipped = 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const BakedSurface& b = in[i];
    auto it = std::find_if(surfaces.begin(), surfaces.end(), [&](const AtlasSurface& s) { return s.building == b.building; });
    if (it == surfaces.end()) {
      ++skipped;
      continue;
    }
    const std::size_t n = static_cast<std::size_t>(it->width) * it->height;
    if (b.colour.width_px != it->width || b.colour.height_px != it->height || b.colour.rgba.size() != n * 4 ||
        b.source_index.size() != n)
      throw std::invalid_argument(fmt::format("baked surface {}: {}x{} texels, this world's atlas has {}x{}",
                                              b.building ? b.building->to_string() : std::string("terrain"),
                                              b.colour.width_px, b.colour.height_px, it->width, it->height));
    for (std::int32_t v : b.source_index)
      if (v < -1 || v >= static_cast<std::int32_t>(b.sources.size()))
        throw std::invalid_argument("baked surface: source index out of range");
    target[i] = &*it;
  }
  ensure_pages(geometry);
  FramebufferScope scope;
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (target[i] == nullptr) continue;
    const BakedSurface& b = in[i];
    const AtlasSurface& s = *target[i];
    std::vector<std::int32_t> global(b.source_index.size());
    std::vector<std::int32_t> map(b.sources.size());
    for (std::size_t k = 0; k < b.sources.size(); ++k) map[k] = source_index_of(b.sources[k].frame_id, b.sources[k].time_ns);
    for (std::size_t k = 0; k < global.size(); ++k)
      global[k] = b.source_index[k] < 0 ? -1 : map[static_cast<std::size_t>(b.source_index[k])];
    glBindTexture(GL_TEXTURE_2D_ARRAY, colour_.get());
    glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, s.place.x, s.place.y, s.place.page, s.width, s.height, 1, GL_RGBA,
                    GL_UNSIGNED_BYTE, b.colour.rgba.data());
    glBindTexture(GL_TEXTURE_2D_ARRAY, index_.get());
    glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, s.place.x, s.place.y, s.place.page, s.width, s.height, 1, GL_RED_INTEGER,
                    GL_INT, global.data());
  }
  glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
  check_gl("loading baked textures");
  return skipped;
}

} // namespace ave::app::render::detail
