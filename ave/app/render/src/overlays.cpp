// Overlays over the world (see overlays.hpp).
#include "overlays.hpp"

#include "gl_util.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <utility>

namespace ave::app::render::detail {
namespace {

struct LineVertex {
  float pos[3];
  float colour[4];
};

// The sprite shader's vertex (sprite.vert): a world point, the other end of its segment, an
// offset in pixels (x, y, mode) and a colour.
struct SpriteVertex {
  float pos[3];
  float other[3];
  float offset[3];
  float colour[4];
};
static_assert(sizeof(SpriteVertex) == 52);

constexpr std::array<float, 4> outline_rgba{0.06f, 0.06f, 0.07f, 1.0f};

void validate_overlay(const OverlayLine& line) {
  if (!std::isfinite(line.width_px) || line.width_px < 1.0f || line.width_px > 64.0f)
    throw std::invalid_argument(fmt::format("overlay line: width_px must be in [1, 64], got {}", line.width_px));
  if (!std::isfinite(line.outline_px) || line.outline_px < 0.0f || line.outline_px > 16.0f)
    throw std::invalid_argument(fmt::format("overlay line: outline_px must be in [0, 16], got {}", line.outline_px));
  for (const auto& p : line.points_W_m)
    if (!p.allFinite()) throw std::invalid_argument("overlay line: non-finite point");
}

void validate_overlay(const OverlayMarker& m) {
  if (!m.p_W_m.allFinite()) throw std::invalid_argument("overlay marker: non-finite position");
  const auto bad = [](float v, float lo, float hi) { return !std::isfinite(v) || v < lo || v > hi; };
  if (bad(m.size_px, 1.0f, 256.0f) || bad(m.stem_px, 0.0f, 256.0f) || bad(m.outline_px, 0.0f, 16.0f))
    throw std::invalid_argument(fmt::format("overlay marker: size_px in [1, 256], stem_px in [0, 256], outline_px in "
                                            "[0, 16] (got {}, {}, {})",
                                            m.size_px, m.stem_px, m.outline_px));
}

void push_sprite(std::vector<SpriteVertex>& v, const Eigen::Vector3d& p, const Eigen::Vector3d& other, float ox, float oy,
                 float mode, const std::array<float, 4>& c) {
  v.push_back({{float(p.x()), float(p.y()), float(p.z())},
               {float(other.x()), float(other.y()), float(other.z())},
               {ox, oy, mode},
               {c[0], c[1], c[2], c[3]}});
}

// A pixel-offset triangle at p (offsets x right, y up).
void push_triangle(std::vector<SpriteVertex>& v, const Eigen::Vector3d& p, const std::array<float, 6>& xy,
                   const std::array<float, 4>& c) {
  for (int i = 0; i < 3; ++i) push_sprite(v, p, p, xy[2 * i], xy[2 * i + 1], 0.0f, c);
}

void push_rect(std::vector<SpriteVertex>& v, const Eigen::Vector3d& p, float x0, float y0, float x1, float y1,
               const std::array<float, 4>& c) {
  push_triangle(v, p, {x0, y0, x1, y0, x1, y1}, c);
  push_triangle(v, p, {x0, y0, x1, y1, x0, y1}, c);
}

// A band `half_px` either side of the segment a-b on screen, and a square joint at b.
void push_band(std::vector<SpriteVertex>& v, const Eigen::Vector3d& a, const Eigen::Vector3d& b, float half_px,
               const std::array<float, 4>& c) {
  // At b the screen direction is reversed (towards a), so its normal is too: b's "-h" lies on a's "+h" side.
  push_sprite(v, a, b, half_px, 0, 1.0f, c);
  push_sprite(v, a, b, -half_px, 0, 1.0f, c);
  push_sprite(v, b, a, half_px, 0, 1.0f, c);
  push_sprite(v, a, b, half_px, 0, 1.0f, c);
  push_sprite(v, b, a, half_px, 0, 1.0f, c);
  push_sprite(v, b, a, -half_px, 0, 1.0f, c);
}

void push_wide_line(std::vector<SpriteVertex>& v, const OverlayLine& line, float half_px, const std::array<float, 4>& c) {
  const auto& pts = line.points_W_m;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) push_band(v, pts[i], pts[i + 1], half_px, c);
  for (const auto& p : pts) push_rect(v, p, -half_px, -half_px, half_px, half_px, c);  // joints and ends
}

void push_marker(std::vector<SpriteVertex>& v, const OverlayMarker& m) {
  const bool pin = m.shape == OverlayMarker::Shape::pin;
  const float r = 0.5f * m.size_px, stem = pin ? m.stem_px : -r, o = m.outline_px;
  const float cy = stem + r;          // the diamond's centre above the point
  const float ro = r + o * 1.41421356f;  // a diamond's edges are at 45 degrees
  const float half_stem = std::max(1.0f, 0.1f * m.size_px);
  if (o > 0) {
    if (pin && stem > 0) push_rect(v, m.p_W_m, -half_stem - o, -o, half_stem + o, cy, outline_rgba);
    push_triangle(v, m.p_W_m, {0, cy - ro, ro, cy, 0, cy + ro}, outline_rgba);
    push_triangle(v, m.p_W_m, {0, cy - ro, 0, cy + ro, -ro, cy}, outline_rgba);
  }
  if (pin && stem > 0) push_rect(v, m.p_W_m, -half_stem, 0, half_stem, cy, m.rgba);
  push_triangle(v, m.p_W_m, {0, cy - r, r, cy, 0, cy + r}, m.rgba);
  push_triangle(v, m.p_W_m, {0, cy - r, 0, cy + r, -r, cy}, m.rgba);
}

// The sprite shader's depth bias, on the CPU.
Eigen::Vector3d depth_biased(const Eigen::Vector3d& p, const Eigen::Vector3d& eye, const DrawOptions& opt) {
  const Eigen::Vector3d to_eye = eye - p;
  const double d = to_eye.norm();
  if (d < 1e-4) return p;
  const double pull = std::min(0.5 * d, std::max(0.0, opt.overlay_depth_bias_m) +
                                            std::clamp(opt.overlay_depth_bias_fraction, 0.0, 0.5) * d);
  return p + to_eye * (pull / d);
}

} // namespace

Overlays::Overlays() {
  line_vao_ = gl::make_vertex_array();
  line_vbo_ = gl::make_buffer();
  glBindVertexArray(line_vao_.get());
  glBindBuffer(GL_ARRAY_BUFFER, line_vbo_.get());
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(LineVertex), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, sizeof(LineVertex), reinterpret_cast<const void*>(3 * sizeof(float)));
  glBindVertexArray(0);
  sprite_vao_ = gl::make_vertex_array();
  sprite_vbo_ = gl::make_buffer();
  glBindVertexArray(sprite_vao_.get());
  glBindBuffer(GL_ARRAY_BUFFER, sprite_vbo_.get());
  const auto stride = static_cast<GLsizei>(sizeof(SpriteVertex));
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(SpriteVertex, pos)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(SpriteVertex, other)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(SpriteVertex, offset)));
  glEnableVertexAttribArray(3);
  glVertexAttribPointer(3, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(SpriteVertex, colour)));
  glBindVertexArray(0);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  check_gl("creating the overlay buffers");
}

void Overlays::set_lines(std::vector<OverlayLine> lines) {
  for (const auto& l : lines) validate_overlay(l);
  lines_ = std::move(lines);
}

void Overlays::set_markers(std::vector<OverlayMarker> markers) {
  for (const auto& m : markers) validate_overlay(m);
  markers_ = std::move(markers);
}

void Overlays::draw_lines(const gl::Program& program, const Eigen::Matrix4d& clip_from_world, const DrawOptions& opt,
                          const std::vector<std::array<Eigen::Vector3d, 2>>& frusta) {
  std::vector<LineVertex> tested, untested;
  auto push = [](std::vector<LineVertex>& v, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const std::array<float, 4>& c) {
    v.push_back({{float(a.x()), float(a.y()), float(a.z())}, {c[0], c[1], c[2], c[3]}});
    v.push_back({{float(b.x()), float(b.y()), float(b.z())}, {c[0], c[1], c[2], c[3]}});
  };
  if (opt.frusta) {
    const std::array<float, 4> colour{1.0f, 0.55f, 0.1f, 1.0f};
    for (const auto& segment : frusta) push(tested, segment[0], segment[1], colour);
  }
  for (const auto& line : lines_) {
    if (!opt.overlay || line.width_px > 1.0f) continue;  // wide lines are sprites (draw_sprites)
    for (std::size_t i = 0; i + 1 < line.points_W_m.size(); ++i)
      push(line.depth_tested ? tested : untested, line.points_W_m[i], line.points_W_m[i + 1], line.rgba);
  }
  if (tested.empty() && untested.empty()) return;
  glUseProgram(program.get());
  set_mat4(program.get(), "u_clip_from_world", clip_from_world);
  glBindVertexArray(line_vao_.get());
  glBindBuffer(GL_ARRAY_BUFFER, line_vbo_.get());
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  for (int pass = 0; pass < 2; ++pass) {
    const auto& v = pass == 0 ? tested : untested;
    if (v.empty()) continue;
    if (pass == 0) glEnable(GL_DEPTH_TEST);
    else glDisable(GL_DEPTH_TEST);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(v.size() * sizeof(LineVertex)), v.data(), GL_STREAM_DRAW);
    glDrawArrays(GL_LINES, 0, static_cast<GLsizei>(v.size()));
  }
  glDisable(GL_BLEND);
  glEnable(GL_DEPTH_TEST);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindVertexArray(0);
}

// Deciding at the point, not per pixel, keeps a marker whole where its diamond overlaps a roof
// nearer the eye than the street it stands in; a point projecting outside the viewport is not
// hidden.
std::optional<std::vector<bool>> Overlays::hidden_markers(const Eigen::Matrix4d& clip_from_world,
                                                          const ViewCamera& camera, const DrawOptions& opt, int w,
                                                          int h) const {
  std::vector<bool> hidden(markers_.size(), false);
  if (!opt.overlay || std::none_of(markers_.begin(), markers_.end(), [](const OverlayMarker& m) { return m.depth_tested; }))
    return hidden;
  check_gl("drawing the world");  // so that an error below is the read-back's
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  for (std::size_t i = 0; i < markers_.size(); ++i) {
    if (!markers_[i].depth_tested) continue;
    const Eigen::Vector4d c = clip_from_world * depth_biased(markers_[i].p_W_m, camera.pose.p_W_m, opt).homogeneous();
    if (!(c.w() > camera.near_m)) continue;  // behind the eye: the shader clips it
    const Eigen::Vector3d ndc = c.head<3>() / c.w();
    const double x = (ndc.x() + 1.0) * 0.5 * w, y = (ndc.y() + 1.0) * 0.5 * h, z = (ndc.z() + 1.0) * 0.5;
    if (!(x >= 0 && y >= 0 && x < w && y < h) || z > 1.0) continue;
    const int x0 = std::clamp(static_cast<int>(x) - 1, 0, std::max(0, w - 3));
    const int y0 = std::clamp(static_cast<int>(y) - 1, 0, std::max(0, h - 3));
    const int bw = std::min(3, w), bh = std::min(3, h);
    std::array<float, 9> depth{};
    glReadPixels(x0, y0, bw, bh, GL_DEPTH_COMPONENT, GL_FLOAT, depth.data());
    const float farthest = *std::max_element(depth.begin(), depth.begin() + bw * bh);
    hidden[i] = static_cast<double>(farthest) < z - 1e-7;
  }
  if (glGetError() != GL_NO_ERROR) return std::nullopt;
  return hidden;
}

void Overlays::draw_sprites(const gl::Program& program, const Eigen::Matrix4d& clip_from_world,
                            const ViewCamera& camera, const DrawOptions& opt, int w, int h,
                            const std::optional<std::vector<bool>>& hidden) {
  if (!opt.overlay || (markers_.empty() && lines_.empty())) return;
  std::array<std::vector<SpriteVertex>, 2> lines_v, markers_v;  // [0] depth tested, [1] not
  for (int fill = 0; fill < 2; ++fill)
    for (const auto& line : lines_) {
      if (line.width_px <= 1.0f || line.points_W_m.empty()) continue;
      auto& v = lines_v[line.depth_tested ? 0 : 1];
      const float half = 0.5f * line.width_px;
      if (fill == 0 && line.outline_px > 0) push_wide_line(v, line, half + line.outline_px, outline_rgba);
      if (fill == 1) push_wide_line(v, line, half, line.rgba);
    }
  std::vector<const OverlayMarker*> order;
  for (std::size_t i = 0; i < markers_.size(); ++i)
    if (!hidden || !(*hidden)[i]) order.push_back(&markers_[i]);
  const Eigen::Vector3d eye = camera.pose.p_W_m;
  std::stable_sort(order.begin(), order.end(), [&](const OverlayMarker* a, const OverlayMarker* b) {
    return (a->p_W_m - eye).squaredNorm() > (b->p_W_m - eye).squaredNorm();
  });
  // Without a depth read-back, depth-tested markers are tested per pixel; with it, never.
  for (const OverlayMarker* m : order) push_marker(markers_v[m->depth_tested && !hidden ? 0 : 1], *m);

  const GLuint p = program.get();
  glUseProgram(p);
  set_mat4(p, "u_clip_from_world", clip_from_world);
  glUniform3f(glGetUniformLocation(p, "u_eye"), float(eye.x()), float(eye.y()), float(eye.z()));
  glUniform2f(glGetUniformLocation(p, "u_viewport_px"), static_cast<float>(w), static_cast<float>(h));
  glUniform1f(glGetUniformLocation(p, "u_bias_m"), static_cast<float>(std::max(0.0, opt.overlay_depth_bias_m)));
  glUniform1f(glGetUniformLocation(p, "u_bias_fraction"),
              static_cast<float>(std::clamp(opt.overlay_depth_bias_fraction, 0.0, 0.5)));
  glUniform1f(glGetUniformLocation(p, "u_near_m"), static_cast<float>(camera.near_m * 1.001));
  glBindVertexArray(sprite_vao_.get());
  glBindBuffer(GL_ARRAY_BUFFER, sprite_vbo_.get());
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_FALSE);
  glDepthFunc(GL_LEQUAL);
  for (const auto* batch : {&lines_v, &markers_v})
    for (int tested = 0; tested < 2; ++tested) {
      const auto& v = (*batch)[static_cast<std::size_t>(tested)];
      if (v.empty()) continue;
      if (tested == 0) glEnable(GL_DEPTH_TEST);
      else glDisable(GL_DEPTH_TEST);
      glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(v.size() * sizeof(SpriteVertex)), v.data(), GL_STREAM_DRAW);
      glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(v.size()));
    }
  glDepthMask(GL_TRUE);
  glDepthFunc(GL_LESS);
  glDisable(GL_BLEND);
  glEnable(GL_DEPTH_TEST);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindVertexArray(0);
}

} // namespace ave::app::render::detail
