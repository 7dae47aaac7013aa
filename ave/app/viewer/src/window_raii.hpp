#pragma once
// RAII owners of the windowed viewer's GLFW, Dear ImGui and GL resources: the GLFW library
// (glfwInit .. glfwTerminate), the window, the ImGui session (context and both backends) and the
// photo overlay's texture. Each releases what it acquired, also when a later step throws, so a
// failed start (no display, no GL 3.3) leaks nothing and the caller can fall back to snapshots.
// It also includes GLFW (GLFW_INCLUDE_NONE: libepoxy resolves GL), ImGui and its backends for
// the viewer's .cpp files, in one order.
// Ownership: each object owns exactly its handle; GlTexture is move-only, the others immovable.
// Not thread-safe; GLFW, ImGui and GL: the window's thread (the one calling run_window, whose
// context is current).
#include "window.hpp"

#include "ave/app/render/gl_context.hpp"
#include "ave/app/render/image.hpp"

#include <epoxy/gl.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <spdlog/spdlog.h>

#include <cstdint>
#include <memory>
#include <utility>

namespace ave::app::viewer::window_detail {

inline void log_glfw_error(int code, const char* description) {
  spdlog::debug("GLFW error 0x{:x}: {}", code, description != nullptr ? description : "");
}

class GlfwLibrary {
public:
  GlfwLibrary() {
    glfwSetErrorCallback(log_glfw_error);
    if (glfwInit() != GLFW_TRUE) throw WindowUnavailable("glfwInit failed (no usable display server)");
  }
  ~GlfwLibrary() { glfwTerminate(); }
  GlfwLibrary(const GlfwLibrary&) = delete;
  GlfwLibrary& operator=(const GlfwLibrary&) = delete;
};

struct WindowDeleter {
  void operator()(GLFWwindow* w) const { glfwDestroyWindow(w); }
};
using WindowPtr = std::unique_ptr<GLFWwindow, WindowDeleter>;

class ImGuiSession {
public:
  explicit ImGuiSession(GLFWwindow* window) {
    IMGUI_CHECKVERSION();
    context_ = ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini left in the working directory
    ImGui::StyleColorsDark();
    // install_callbacks: ImGui chains to the callbacks the viewer installed before it.
    if (!ImGui_ImplGlfw_InitForOpenGL(window, true)) {
      ImGui::DestroyContext(context_);
      throw app::render::RenderError("ImGui_ImplGlfw_InitForOpenGL failed");
    }
    if (!ImGui_ImplOpenGL3_Init("#version 330 core")) {
      ImGui_ImplGlfw_Shutdown();
      ImGui::DestroyContext(context_);
      throw app::render::RenderError("ImGui_ImplOpenGL3_Init failed");
    }
  }
  ~ImGuiSession() {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext(context_);
  }
  ImGuiSession(const ImGuiSession&) = delete;
  ImGuiSession& operator=(const ImGuiSession&) = delete;

private:
  ImGuiContext* context_ = nullptr;
};

// A GL texture holding one photo for the overlay.
class GlTexture {
public:
  GlTexture() = default;
  explicit GlTexture(const app::render::Rgba8Image& image) {
    glGenTextures(1, &id_);
    glBindTexture(GL_TEXTURE_2D, id_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, image.width_px, image.height_px, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                 image.rgba.data());
    glBindTexture(GL_TEXTURE_2D, 0);
  }
  ~GlTexture() {
    if (id_ != 0) glDeleteTextures(1, &id_);
  }
  GlTexture(GlTexture&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  GlTexture& operator=(GlTexture&& o) noexcept {
    if (this != &o) {
      if (id_ != 0) glDeleteTextures(1, &id_);
      id_ = std::exchange(o.id_, 0);
    }
    return *this;
  }
  GLuint id() const { return id_; }
  ImTextureID imgui_id() const { return reinterpret_cast<ImTextureID>(static_cast<std::uintptr_t>(id_)); }

private:
  GLuint id_ = 0;
};

} // namespace ave::app::viewer::window_detail
