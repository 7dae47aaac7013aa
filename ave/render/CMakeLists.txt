# ave_render: the OpenGL 3.3 core renderer (buildings, terrain, projective texturing of posed
# photos, baked surface textures) and offscreen EGL contexts. Shaders are embedded as C++ raw
# string literals (src/shaders.hpp), so the library needs no files at run time.
ave_library(ave_render
  SOURCES src/gl_context.cpp src/image.cpp src/scene_renderer.cpp src/atlas_layout.cpp
          src/camera_math.cpp
  PUBLIC_DEPS ave_world_camera ave_world_model Eigen3::Eigen
  PRIVATE_DEPS ave_core ave_geo PkgConfig::EPOXY PkgConfig::EGL ave_dep_opencv fmt::fmt)
