// Projector slots (see projector_slots.hpp).
#include "projector_slots.hpp"

#include "gl_util.hpp"
#include "shader_program.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace ave::app::render::detail {
namespace {

// std140 mirror of world.frag's ProjectorData (the shader's comment there still calls it
// "ProjectorBlock in scene_renderer.cpp": the GLSL text is kept byte for byte). The block is
// max_projectors of these, then max_projectors vec4 (u_misc).
struct ProjectorBlockEntry {
  float rot0[4], rot1[4], rot2[4], centre[4], intr[4], dist[4], ext[4], scale[4];
};
static_assert(sizeof(ProjectorBlockEntry) == 128);

bool same_camera(const world::camera::CameraIntrinsics& a, const world::camera::CameraIntrinsics& b) {
  return a.width_px == b.width_px && a.height_px == b.height_px && a.fx_px == b.fx_px && a.fy_px == b.fy_px &&
         a.cx_px == b.cx_px && a.cy_px == b.cy_px && a.k1 == b.k1 && a.k2 == b.k2;
}
bool same_pose(const world::camera::CameraPose& a, const world::camera::CameraPose& b) {
  return a.q_W_C.coeffs() == b.q_W_C.coeffs() && a.p_W_m == b.p_W_m;
}

} // namespace

ProjectorSlots::ProjectorSlots(const RendererOptions& options)
    : max_projectors_(options.max_projectors),
      max_per_fragment_(options.max_projectors_per_fragment),
      depth_map_size_px_(options.depth_map_size_px) {
  ubo_ = gl::make_buffer();
  glBindBuffer(GL_UNIFORM_BUFFER, ubo_.get());
  glBufferData(GL_UNIFORM_BUFFER, static_cast<GLsizeiptr>(ubo_bytes()), nullptr, GL_DYNAMIC_DRAW);
  glBindBuffer(GL_UNIFORM_BUFFER, 0);
  fbo_ = gl::make_framebuffer();
  check_gl("creating the projector buffers");
}

std::size_t ProjectorSlots::ubo_bytes() const {
  return static_cast<std::size_t>(max_projectors_) * (sizeof(ProjectorBlockEntry) + 16);
}

// ---- the projector set ------------------------------------------------------------------------

void ProjectorSlots::set(Projector projector) {
  auto [it, inserted] = entries_.try_emplace(projector.frame_id);
  Entry& e = it->second;
  const bool camera_changed = inserted || !same_camera(e.projector.intrinsics, projector.intrinsics) ||
                              !same_pose(e.projector.pose, projector.pose);
  e.projector = std::move(projector);
  e.image_version = next_version_++;
  if (camera_changed) {
    e.camera_version = next_version_++;
    e.extents = undistorted_extents(e.projector.intrinsics);
    const double ew = e.extents.x_max - e.extents.x_min, eh = e.extents.y_max - e.extents.y_min;
    const int d = depth_map_size_px_;
    e.depth_w = ew >= eh ? d : std::max(1, static_cast<int>(std::lround(d * ew / eh)));
    e.depth_h = eh >= ew ? d : std::max(1, static_cast<int>(std::lround(d * eh / ew)));
  }
}

void ProjectorSlots::set_opacity(std::int64_t frame_id, float opacity) {
  auto it = entries_.find(frame_id);
  if (it == entries_.end()) return;
  if (!std::isfinite(opacity)) throw std::invalid_argument("set_projector_opacity: opacity must be finite");
  it->second.projector.opacity = std::clamp(opacity, 0.0f, 1.0f);
}

void ProjectorSlots::remove(std::int64_t frame_id) {
  auto it = entries_.find(frame_id);
  if (it == entries_.end()) return;
  if (it->second.slot >= 0) slots_[static_cast<std::size_t>(it->second.slot)] = Slot{};
  entries_.erase(it);
}

void ProjectorSlots::clear() {
  entries_.clear();
  for (auto& s : slots_) s = Slot{};
}

std::vector<std::int64_t> ProjectorSlots::ids() const {
  std::vector<std::int64_t> out;
  for (const auto& [id, e] : entries_) out.push_back(id);
  return out;
}

std::vector<ProjectorSlots::Entry*> ProjectorSlots::select(std::optional<std::int64_t> at_time,
                                                           const Eigen::Matrix4d* view_clip_from_world,
                                                           const WorldGeometry& geometry) {
  std::vector<Entry*> out;
  std::array<Eigen::Vector4d, 6> planes{};
  if (view_clip_from_world != nullptr) planes = frustum_planes(*view_clip_from_world);
  for (auto& [id, e] : entries_) {
    if (at_time && e.projector.time_ns > *at_time) continue;
    if (!(e.projector.opacity > 0.0f)) continue;
    if (view_clip_from_world != nullptr) {
      // Conservative: culled only when the projector's frustum (apex and far corners) lies
      // wholly outside one plane of the view frustum.
      const double far_m = geometry.far_for(e.projector.pose.p_W_m);
      std::array<Eigen::Vector3d, 5> pts;
      pts[0] = e.projector.pose.p_W_m;
      const auto& x = e.extents;
      const std::array<Eigen::Vector2d, 4> corners{Eigen::Vector2d(x.x_min, x.y_min), Eigen::Vector2d(x.x_max, x.y_min),
                                                   Eigen::Vector2d(x.x_max, x.y_max), Eigen::Vector2d(x.x_min, x.y_max)};
      for (std::size_t k = 0; k < 4; ++k)
        pts[k + 1] = e.projector.pose.to_world(Eigen::Vector3d(corners[k].x(), corners[k].y(), 1.0) * far_m);
      bool culled = false;
      for (const auto& plane : planes) {
        bool all_out = true;
        for (const auto& p : pts) all_out = all_out && plane.head<3>().dot(p) + plane.w() < 0;
        if (all_out) {
          culled = true;
          break;
        }
      }
      if (culled) continue;
    }
    out.push_back(&e);
  }
  std::sort(out.begin(), out.end(), [](const Entry* a, const Entry* b) {
    return a->projector.time_ns != b->projector.time_ns ? a->projector.time_ns > b->projector.time_ns
                                                        : a->projector.frame_id > b->projector.frame_id;
  });
  if (out.size() > static_cast<std::size_t>(max_projectors_)) out.resize(static_cast<std::size_t>(max_projectors_));
  return out;
}

std::vector<ProjectorSlots::Entry*> ProjectorSlots::bake_order(std::optional<std::int64_t> at_time) {
  std::vector<Entry*> order;
  for (auto& [id, e] : entries_)
    if ((!at_time || e.projector.time_ns <= *at_time) && e.projector.opacity > 0.0f) order.push_back(&e);
  std::sort(order.begin(), order.end(), [](const Entry* a, const Entry* b) {
    return a->projector.time_ns != b->projector.time_ns ? a->projector.time_ns < b->projector.time_ns
                                                        : a->projector.frame_id < b->projector.frame_id;
  });
  return order;
}

std::optional<std::int64_t> ProjectorSlots::newest_time(std::optional<std::int64_t> at_time) const {
  std::optional<std::int64_t> newest;
  for (const auto& [id, e] : entries_) {
    if (at_time && e.projector.time_ns > *at_time) continue;
    if (!newest || e.projector.time_ns > *newest) newest = e.projector.time_ns;
  }
  return newest;
}

std::vector<std::array<Eigen::Vector3d, 2>> ProjectorSlots::frustum_segments(std::optional<std::int64_t> at_time,
                                                                             double length_m) const {
  std::vector<std::array<Eigen::Vector3d, 2>> out;
  for (const auto& [id, e] : entries_) {
    if (at_time && e.projector.time_ns > *at_time) continue;
    const auto& k = e.projector.intrinsics;
    std::array<Eigen::Vector3d, 4> corner;
    const std::array<Eigen::Vector2d, 4> px{Eigen::Vector2d(0, 0), Eigen::Vector2d(k.width_px, 0),
                                            Eigen::Vector2d(k.width_px, k.height_px), Eigen::Vector2d(0, k.height_px)};
    for (std::size_t c = 0; c < 4; ++c) {
      const Eigen::Vector3d ray = k.unproject(px[c]);
      corner[c] = e.projector.pose.to_world(ray / std::max(ray.z(), 1e-6) * length_m);
    }
    for (std::size_t c = 0; c < 4; ++c) {
      out.push_back({e.projector.pose.p_W_m, corner[c]});
      out.push_back({corner[c], corner[(c + 1) % 4]});
    }
  }
  return out;
}

// ---- GPU residency ----------------------------------------------------------------------------

// Grows the image and depth arrays to `capacity` layers of at least w x h (images), keeping
// what the existing layers hold (copied layer by layer through the framebuffer).
void ProjectorSlots::grow_arrays(int capacity, int w, int h) {
  const int old_capacity = static_cast<int>(slots_.size());
  const int new_w = std::max(w, image_layer_w_), new_h = std::max(h, image_layer_h_);
  const int d = depth_map_size_px_;
  const bool grow_images = capacity > old_capacity || new_w > image_layer_w_ || new_h > image_layer_h_;
  const bool grow_depths = capacity > old_capacity;
  FramebufferScope scope;
  auto reallocate = [&](gl::Texture& array, GLenum internal, GLenum format, GLenum type, int lw, int lh, int old_w,
                        int old_h, GLint filter) {
    gl::Texture fresh = gl::make_texture();
    glBindTexture(GL_TEXTURE_2D_ARRAY, fresh.get());
    glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, static_cast<GLint>(internal), lw, lh, capacity, 0, format, type, nullptr);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, filter);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, filter);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAX_LEVEL, 0);
    if (array && old_w > 0 && old_h > 0) {
      glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_.get());
      for (int layer = 0; layer < old_capacity; ++layer) {
        glFramebufferTextureLayer(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, array.get(), 0, layer);
        glReadBuffer(GL_COLOR_ATTACHMENT0);
        glCopyTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, layer, 0, 0, old_w, old_h);
      }
      glFramebufferTextureLayer(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, 0, 0, 0);
    }
    glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
    array = std::move(fresh);
  };
  if (grow_images)
    reallocate(image_array_, GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE, new_w, new_h, image_layer_w_, image_layer_h_,
               GL_LINEAR);
  if (grow_depths) reallocate(depth_array_, GL_R32F, GL_RED, GL_FLOAT, d, d, d, d, GL_NEAREST);
  image_layer_w_ = new_w, image_layer_h_ = new_h;
  slots_.resize(static_cast<std::size_t>(std::max(capacity, old_capacity)));
  check_gl("allocating projector texture arrays");
}

void ProjectorSlots::make_resident(const std::vector<Entry*>& active, const WorldGeometry& geometry,
                                   const gl::Program& depth_program) {
  ++frame_counter_;
  int max_w = 1, max_h = 1;
  for (Entry* e : active)
    max_w = std::max(max_w, e->projector.image.width_px), max_h = std::max(max_h, e->projector.image.height_px);
  int needed = static_cast<int>(active.size());
  int capacity = std::max(1, static_cast<int>(slots_.size()));
  while (capacity < needed) capacity *= 2;
  capacity = std::min(capacity, max_projectors_);
  if (capacity > static_cast<int>(slots_.size()) || max_w > image_layer_w_ || max_h > image_layer_h_ || !image_array_)
    grow_arrays(capacity, max_w, max_h);
  std::vector<bool> taken(slots_.size(), false);
  for (Entry* e : active)
    if (e->slot >= 0) taken[static_cast<std::size_t>(e->slot)] = true;
  for (Entry* e : active) {
    if (e->slot >= 0) continue;
    // A free slot, else the least recently used one not needed now.
    int best = -1;
    for (std::size_t s = 0; s < slots_.size(); ++s) {
      if (taken[s]) continue;
      if (!slots_[s].used) {
        best = static_cast<int>(s);
        break;
      }
      if (best < 0 || slots_[s].last_used < slots_[static_cast<std::size_t>(best)].last_used) best = static_cast<int>(s);
    }
    if (best < 0) throw RenderError("internal: no projector slot free");
    Slot& slot = slots_[static_cast<std::size_t>(best)];
    if (slot.used) {
      auto it = entries_.find(slot.frame_id);
      if (it != entries_.end()) it->second.slot = -1;
    }
    slot = Slot{e->projector.frame_id, true, 0, 0, 0, 0};
    e->slot = best;
    taken[static_cast<std::size_t>(best)] = true;
  }
  for (Entry* e : active) {
    Slot& slot = slots_[static_cast<std::size_t>(e->slot)];
    slot.last_used = frame_counter_;
    if (slot.image_version != e->image_version) {
      const Rgba8Image& img = e->projector.image;
      glBindTexture(GL_TEXTURE_2D_ARRAY, image_array_.get());
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, e->slot, img.width_px, img.height_px, 1, GL_RGBA,
                      GL_UNSIGNED_BYTE, img.rgba.data());
      glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
      slot.image_version = e->image_version;
    }
    if (slot.camera_version != e->camera_version || slot.geometry_version != geometry.version()) {
      render_depth_map(*e, geometry, depth_program);
      slot.camera_version = e->camera_version;
      slot.geometry_version = geometry.version();
    }
  }
  check_gl("updating projector slots");
}

void ProjectorSlots::ensure_depth_map_depth() {
  const int d = depth_map_size_px_;
  if (depth_map_depth_ && depth_map_depth_side_ == d) return;
  depth_map_depth_ = gl::make_renderbuffer();
  glBindRenderbuffer(GL_RENDERBUFFER, depth_map_depth_.get());
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, d, d);
  glBindRenderbuffer(GL_RENDERBUFFER, 0);
  depth_map_depth_side_ = d;
}

void ProjectorSlots::render_depth_map(const Entry& e, const WorldGeometry& geometry, const gl::Program& depth_program) {
  FramebufferScope scope;
  ensure_depth_map_depth();
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.get());
  glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, depth_array_.get(), 0, e.slot);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_map_depth_.get());
  const GLenum buffers[] = {GL_COLOR_ATTACHMENT0};
  glDrawBuffers(1, buffers);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw RenderError("depth-map framebuffer incomplete");
  glViewport(0, 0, e.depth_w, e.depth_h);
  const float inf[4] = {std::numeric_limits<float>::infinity(), 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, inf);
  glClearDepth(1.0);
  glClear(GL_DEPTH_BUFFER_BIT);
  const Eigen::Matrix4d c_w = camera_from_world(e.projector.pose);
  const double near_m = 0.05;
  geometry.draw_depth(depth_program,
                      clip_from_camera(e.extents, near_m, geometry.far_for(e.projector.pose.p_W_m)) * c_w, c_w);
  glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, 0, 0, 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, 0);
  ++depth_renders_;
  check_gl("rendering a projector depth map");
}

// ---- what the shaders read --------------------------------------------------------------------

void ProjectorSlots::upload_block(const std::vector<Entry*>& active, std::int64_t newest_ns, const BlendOptions& blend) {
  std::vector<std::uint8_t> bytes(ubo_bytes(), 0);
  auto* block = reinterpret_cast<ProjectorBlockEntry*>(bytes.data());
  auto* misc =
      reinterpret_cast<float*>(bytes.data() + static_cast<std::size_t>(max_projectors_) * sizeof(ProjectorBlockEntry));
  for (std::size_t i = 0; i < active.size(); ++i) {
    const Entry& e = *active[i];
    const Projector& p = e.projector;
    const Eigen::Matrix4d c_w = camera_from_world(p.pose);
    ProjectorBlockEntry& b = block[i];
    for (int k = 0; k < 4; ++k) {
      b.rot0[k] = static_cast<float>(c_w(0, k));
      b.rot1[k] = static_cast<float>(c_w(1, k));
      b.rot2[k] = static_cast<float>(c_w(2, k));
    }
    for (int k = 0; k < 3; ++k) b.centre[k] = static_cast<float>(p.pose.p_W_m[k]);
    b.centre[3] = static_cast<float>(e.slot);
    const auto& k = p.intrinsics;
    b.intr[0] = static_cast<float>(k.fx_px / k.width_px), b.intr[1] = static_cast<float>(k.fy_px / k.height_px);
    b.intr[2] = static_cast<float>(k.cx_px / k.width_px), b.intr[3] = static_cast<float>(k.cy_px / k.height_px);
    const double age_s = static_cast<double>(newest_ns - p.time_ns) * 1e-9;
    const double recency = std::exp2(-std::max(age_s, 0.0) / blend.recency_half_life_s);
    b.dist[0] = static_cast<float>(k.k1), b.dist[1] = static_cast<float>(k.k2);
    b.dist[2] = static_cast<float>(std::max(recency, 1e-30)), b.dist[3] = std::clamp(p.opacity, 0.0f, 1.0f);
    b.ext[0] = static_cast<float>(e.extents.x_min), b.ext[1] = static_cast<float>(e.extents.x_max);
    b.ext[2] = static_cast<float>(e.extents.y_min), b.ext[3] = static_cast<float>(e.extents.y_max);
    b.scale[0] = static_cast<float>(p.image.width_px) / static_cast<float>(image_layer_w_);
    b.scale[1] = static_cast<float>(p.image.height_px) / static_cast<float>(image_layer_h_);
    b.scale[2] = static_cast<float>(e.depth_w) / static_cast<float>(depth_map_size_px_);
    b.scale[3] = static_cast<float>(e.depth_h) / static_cast<float>(depth_map_size_px_);
    misc[4 * i + 0] = static_cast<float>(k.fx_px * p.image.width_px / k.width_px);  // uploaded image px
    misc[4 * i + 1] = static_cast<float>((e.extents.x_max - e.extents.x_min) / e.depth_w);
  }
  glBindBuffer(GL_UNIFORM_BUFFER, ubo_.get());
  glBufferSubData(GL_UNIFORM_BUFFER, 0, static_cast<GLsizeiptr>(bytes.size()), bytes.data());
  glBindBuffer(GL_UNIFORM_BUFFER, 0);
}

void ProjectorSlots::set_blend_uniforms(GLuint program, const BlendOptions& blend) const {
  glUniform2f(glGetUniformLocation(program, "u_image_half_texel"), 0.5f / static_cast<float>(std::max(image_layer_w_, 1)),
              0.5f / static_cast<float>(std::max(image_layer_h_, 1)));
  glUniform1i(glGetUniformLocation(program, "u_max_per_fragment"),
              max_per_fragment_ > 0 ? max_per_fragment_ : max_supported_projectors);
  glUniform1f(glGetUniformLocation(program, "u_angle_power"), static_cast<float>(blend.angle_power));
  glUniform1f(glGetUniformLocation(program, "u_resolution_power"), static_cast<float>(blend.resolution_power));
}

void ProjectorSlots::bind_inputs() const {
  glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit_images));
  glBindTexture(GL_TEXTURE_2D_ARRAY, image_array_.get());
  glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit_depths));
  glBindTexture(GL_TEXTURE_2D_ARRAY, depth_array_.get());
  glActiveTexture(GL_TEXTURE0);
  glBindBufferBase(GL_UNIFORM_BUFFER, projector_block_binding, ubo_.get());
}

} // namespace ave::app::render::detail
