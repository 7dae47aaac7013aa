#pragma once
// OpenGL contexts without a window. The viewer makes its own window context (GLFW); everything
// here works with whichever context is current on the calling thread.
#include <memory>
#include <stdexcept>
#include <string>

namespace ave::app::render {

// A GL or EGL failure; the message names the step that failed (e.g. "eglInitialize (device
// platform): EGL_NOT_INITIALIZED") and, for shaders, the shader's name and the driver's log.
class RenderError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// An OpenGL 3.3 core context with no display server: EGL on the device platform
// (EGL_EXT_platform_device: a GPU, or Mesa's software device), falling back to Mesa's surfaceless
// platform. It is current on the creating thread after create(); draw into framebuffer objects.
class OffscreenContext {
public:
  static OffscreenContext create();  // throws RenderError when neither platform gives a context

  OffscreenContext(OffscreenContext&&) noexcept;
  OffscreenContext& operator=(OffscreenContext&&) noexcept;
  ~OffscreenContext();

  void make_current();
  std::string renderer() const;  // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  std::string platform() const;  // "device" or "surfaceless"

private:
  struct Impl;
  explicit OffscreenContext(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

} // namespace ave::app::render
