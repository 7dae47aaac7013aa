// Offscreen OpenGL 3.3 core contexts through EGL, without a window system.
//
// Why EGL_EXT_platform_device first: it needs no display server and picks a real GPU where there
// is one (NVIDIA's and Mesa's drivers both expose devices); on machines with only Mesa it lists
// Mesa's software device, which gives llvmpipe. Mesa's surfaceless platform is the fallback for
// EGL implementations without device enumeration. No EGLConfig and no surface are used
// (EGL_KHR_no_config_context, EGL_KHR_surfaceless_context): all drawing goes into FBOs.
#include "ave/app/render/gl_context.hpp"

#include <epoxy/egl.h>
#include <epoxy/gl.h>
#include <fmt/format.h>

#include <cstring>
#include <string_view>
#include <vector>

namespace ave::app::render {
namespace {

std::string egl_error_name(EGLint code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: return fmt::format("EGL error 0x{:04x}", code);
  }
}

bool has_extension(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  std::string_view rest(list);
  while (!rest.empty()) {
    const auto space = rest.find(' ');
    const std::string_view word = rest.substr(0, space);
    if (word == name) return true;
    if (space == std::string_view::npos) break;
    rest.remove_prefix(space + 1);
  }
  return false;
}

} // namespace

struct OffscreenContext::Impl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  bool terminate_display = false;  // only when the display counts references (see try_display)
  std::string platform;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl() { release(); }

  void release() {
    if (display == EGL_NO_DISPLAY) return;
    if (eglGetCurrentContext() == context) eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
    // EGL displays are per-process singletons: terminating one would pull the rug from under any
    // other context on the same display, so we only terminate when EGL_KHR_display_reference
    // makes eglTerminate count references.
    if (terminate_display) eglTerminate(display);
    eglReleaseThread();
    context = EGL_NO_CONTEXT;
    display = EGL_NO_DISPLAY;
  }

  // Initialises `dpy` and creates a current 3.3 core context on it; on failure returns why and
  // leaves nothing behind.
  std::string try_display(EGLDisplay dpy, bool tracks_references, const std::string& what) {
    if (dpy == EGL_NO_DISPLAY) return fmt::format("eglGetPlatformDisplay ({}): {}", what, egl_error_name(eglGetError()));
    EGLint major = 0, minor = 0;
    if (eglInitialize(dpy, &major, &minor) != EGL_TRUE)
      return fmt::format("eglInitialize ({}): {}", what, egl_error_name(eglGetError()));
    auto fail = [&](const std::string& step) {
      const std::string why = fmt::format("{} ({}): {}", step, what, egl_error_name(eglGetError()));
      if (tracks_references) eglTerminate(dpy);
      return why;
    };
    const char* extensions = eglQueryString(dpy, EGL_EXTENSIONS);
    if (!has_extension(extensions, "EGL_KHR_no_config_context") && !has_extension(extensions, "EGL_MESA_configless_context"))
      return fail("EGL_KHR_no_config_context missing");
    if (!has_extension(extensions, "EGL_KHR_surfaceless_context")) return fail("EGL_KHR_surfaceless_context missing");
    if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) return fail("eglBindAPI(EGL_OPENGL_API)");
    const EGLint attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                 EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    EGLContext ctx = eglCreateContext(dpy, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attributes);
    if (ctx == EGL_NO_CONTEXT) return fail("eglCreateContext (OpenGL 3.3 core)");
    if (eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx) != EGL_TRUE) {
      const std::string why = fail("eglMakeCurrent (surfaceless)");
      eglDestroyContext(dpy, ctx);
      return why;
    }
    display = dpy;
    context = ctx;
    terminate_display = tracks_references;
    return {};
  }
};

OffscreenContext OffscreenContext::create() {
  auto impl = std::make_unique<Impl>();
  std::vector<std::string> failures;
  const char* client_extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (client_extensions == nullptr) throw RenderError("eglQueryString(EGL_EXTENSIONS): EGL client extensions unavailable");
  const bool references = has_extension(client_extensions, "EGL_KHR_display_reference");
  const EGLint track_attributes[] = {EGL_TRACK_REFERENCES_KHR, EGL_TRUE, EGL_NONE};
  const EGLint* display_attributes = references ? track_attributes : nullptr;

  // eglGetPlatformDisplayEXT (EGL_EXT_platform_base) rather than EGL 1.5's eglGetPlatformDisplay:
  // libepoxy only resolves the core entry point once a display reports EGL 1.5.
  if (!has_extension(client_extensions, "EGL_EXT_platform_base"))
    throw RenderError("EGL_EXT_platform_base: not supported by this EGL (no platform displays)");
  if (has_extension(client_extensions, "EGL_EXT_platform_device") &&
      has_extension(client_extensions, "EGL_EXT_device_enumeration")) {
    EGLint count = 0;
    if (eglQueryDevicesEXT(0, nullptr, &count) != EGL_TRUE || count <= 0) {
      failures.push_back(fmt::format("eglQueryDevicesEXT: {} ({} devices)", egl_error_name(eglGetError()), count));
    } else {
      std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
      eglQueryDevicesEXT(count, devices.data(), &count);
      for (EGLint i = 0; i < count && impl->display == EGL_NO_DISPLAY; ++i) {
        EGLDisplay dpy = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[static_cast<std::size_t>(i)], display_attributes);
        std::string why = impl->try_display(dpy, references, fmt::format("device platform, device {}", i));
        if (why.empty()) impl->platform = "device";
        else failures.push_back(std::move(why));
      }
    }
  } else {
    failures.push_back("EGL_EXT_platform_device: not supported by this EGL");
  }
  if (impl->display == EGL_NO_DISPLAY) {
    if (has_extension(client_extensions, "EGL_MESA_platform_surfaceless")) {
      EGLDisplay dpy = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, display_attributes);
      std::string why = impl->try_display(dpy, references, "surfaceless platform");
      if (why.empty()) impl->platform = "surfaceless";
      else failures.push_back(std::move(why));
    } else {
      failures.push_back("EGL_MESA_platform_surfaceless: not supported by this EGL");
    }
  }
  if (impl->display == EGL_NO_DISPLAY) {
    std::string message = "no offscreen OpenGL 3.3 core context:";
    for (const auto& f : failures) message += "\n  " + f;
    throw RenderError(message);
  }
  return OffscreenContext(std::move(impl));
}

OffscreenContext::OffscreenContext(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
OffscreenContext::OffscreenContext(OffscreenContext&&) noexcept = default;
OffscreenContext& OffscreenContext::operator=(OffscreenContext&&) noexcept = default;
OffscreenContext::~OffscreenContext() = default;

void OffscreenContext::make_current() {
  if (!impl_) throw RenderError("make_current: moved-from OffscreenContext");
  if (eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, impl_->context) != EGL_TRUE)
    throw RenderError("eglMakeCurrent: " + egl_error_name(eglGetError()));
}

std::string OffscreenContext::renderer() const {
  if (!impl_) return {};
  const GLubyte* name = glGetString(GL_RENDERER);
  return name != nullptr ? std::string(reinterpret_cast<const char*>(name)) : std::string();
}

std::string OffscreenContext::platform() const { return impl_ ? impl_->platform : std::string(); }

} // namespace ave::app::render
