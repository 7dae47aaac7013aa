// Shader program building (see shader_program.hpp).
#include "shader_program.hpp"

#include "gl_util.hpp"
#include "shader_sources.hpp"  // generated from ../shaders/ (embed_shaders.cmake)

#include <fmt/format.h>

#include <algorithm>

namespace ave::app::render::detail {
namespace {

gl::Shader compile_shader(GLenum type, const std::string& name, const std::string& source) {
  gl::Shader shader(glCreateShader(type));
  const char* text = source.c_str();
  glShaderSource(shader.get(), 1, &text, nullptr);
  glCompileShader(shader.get());
  GLint ok = 0;
  glGetShaderiv(shader.get(), GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint length = 0;
    glGetShaderiv(shader.get(), GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetShaderInfoLog(shader.get(), length, nullptr, log.data());
    throw RenderError(fmt::format("compiling shader '{}': {}", name, log.c_str()));
  }
  return shader;
}

} // namespace

gl::Program link_program(const std::string& name, const std::string& prefix, const char* vs, const char* fs) {
  const std::string header = "#version 330 core\n" + prefix;
  gl::Shader v = compile_shader(GL_VERTEX_SHADER, name + ".vert", header + vs);
  gl::Shader f = compile_shader(GL_FRAGMENT_SHADER, name + ".frag", header + fs);
  gl::Program program(glCreateProgram());
  glAttachShader(program.get(), v.get());
  glAttachShader(program.get(), f.get());
  glLinkProgram(program.get());
  GLint ok = 0;
  glGetProgramiv(program.get(), GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    GLint length = 0;
    glGetProgramiv(program.get(), GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetProgramInfoLog(program.get(), length, nullptr, log.data());
    throw RenderError(fmt::format("linking shader program '{}': {}", name, log.c_str()));
  }
  return program;
}

ScenePrograms::ScenePrograms(int max_projectors) {
  const std::string defines = fmt::format("#define MAX_PROJECTORS {}\n", max_projectors);
  world = link_program("world", defines, shaders::world_vertex, shaders::world_fragment);
  bake = link_program("bake", defines + "#define BAKE 1\n", shaders::world_vertex, shaders::world_fragment);
  depth = link_program("depth", "", shaders::depth_vertex, shaders::depth_fragment);
  lines = link_program("lines", "", shaders::line_vertex, shaders::line_fragment);
  sprites = link_program("sprites", "", shaders::sprite_vertex, shaders::line_fragment);
  for (GLuint p : {world.get(), bake.get()}) {
    glUniformBlockBinding(p, glGetUniformBlockIndex(p, "Projectors"), projector_block_binding);
    glUseProgram(p);
    glUniform1i(glGetUniformLocation(p, "u_images"), unit_images);
    glUniform1i(glGetUniformLocation(p, "u_depths"), unit_depths);
    glUniform1i(glGetUniformLocation(p, "u_baked_colour"), unit_baked_colour);
    glUniform1i(glGetUniformLocation(p, "u_baked_index"), unit_baked_index);
  }
  glUseProgram(0);
  check_gl("creating shader programs");
}

void unbind_world_inputs() {
  for (GLint unit : {unit_baked_index, unit_baked_colour, unit_depths, unit_images}) {
    glActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit));
    glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
  }
  glBindBufferBase(GL_UNIFORM_BUFFER, projector_block_binding, 0);
}

} // namespace ave::app::render::detail
