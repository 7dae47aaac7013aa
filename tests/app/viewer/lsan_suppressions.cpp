// LeakSanitizer suppressions for the viewer's GL tests, from lsan.supp beside this file (CMake
// embeds it): the sanitizer runtime calls this weak hook at start-up, so the ASan+UBSan suite
// needs no LSAN_OPTIONS. Only Mesa, X and LLVM frames are listed there: a leak in AVE's own code
// (or GLFW's or ImGui's) is still reported. Without sanitizers nothing calls it.
#include <dlfcn.h>

#include <initializer_list>

extern "C" const char* __lsan_default_suppressions();

extern "C" const char* __lsan_default_suppressions() {
  return
#include "viewer_lsan_suppressions.inc"
      ;
}

// GCC defines __SANITIZE_ADDRESS__; clang 14 only answers __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define AVE_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define AVE_TEST_ASAN 1
#endif
#endif

#if defined(AVE_TEST_ASAN)
namespace {
// GLFW unloads libGL (and glvnd the Mesa vendor library and its driver) at glfwTerminate, so
// what Mesa keeps until exit would be reported from "<unknown module>" frames that no
// suppression can name. Pinning the libraries (RTLD_NODELETE) keeps their names in the stacks.
struct PinGlLibraries {
  PinGlLibraries() {
    for (const char* lib : {"libGL.so.1", "libGLX.so.0", "libGLX_mesa.so.0", "libEGL.so.1", "libEGL_mesa.so.0",
                            "libgallium_dri.so", "swrast_dri.so", "/usr/lib/x86_64-linux-gnu/dri/swrast_dri.so"})
      dlopen(lib, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
  }
};
const PinGlLibraries pin_gl_libraries;
} // namespace
#endif
