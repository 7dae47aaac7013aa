#pragma once
// GL helpers shared by the renderer's parts: the error check, matrix uniforms, and a scope that
// gives the caller's framebuffer bindings and viewport back. They all call GL, so they run on the
// thread whose context is current (the renderer's contract) and on no other.
#include "ave/app/render/gl_context.hpp"

#include <Eigen/Core>
#include <epoxy/gl.h>
#include <fmt/format.h>

namespace ave::app::render::detail {

// Throws RenderError naming `step` when GL has recorded an error since the last check.
inline void check_gl(const char* step) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR) throw RenderError(fmt::format("{}: OpenGL error 0x{:04x}", step, e));
}

// Sets the mat4 uniform `name` of `program` (the program in use) from a double matrix, as float.
inline void set_mat4(GLuint program, const char* name, const Eigen::Matrix4d& m) {
  const Eigen::Matrix4f f = m.cast<float>();  // column-major, as GL wants
  glUniformMatrix4fv(glGetUniformLocation(program, name), 1, GL_FALSE, f.data());
}

// Restores the caller's framebuffer bindings and viewport when a pass that uses its own FBO ends
// (also when it throws).
class FramebufferScope {
public:
  FramebufferScope() {
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &draw_);
    glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &read_);
    glGetIntegerv(GL_VIEWPORT, viewport_);
  }
  FramebufferScope(const FramebufferScope&) = delete;
  FramebufferScope& operator=(const FramebufferScope&) = delete;
  ~FramebufferScope() {
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(draw_));
    glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(read_));
    glViewport(viewport_[0], viewport_[1], viewport_[2], viewport_[3]);
  }

private:
  GLint draw_ = 0, read_ = 0;
  GLint viewport_[4] = {0, 0, 0, 0};
};

} // namespace ave::app::render::detail
