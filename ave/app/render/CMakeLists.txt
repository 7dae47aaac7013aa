# ave_app_render: the OpenGL 3.3 core renderer (buildings, terrain, projective texturing of posed
# photos, baked surface textures) and offscreen EGL contexts. The GLSL sources (shaders/, one file
# per stage) are embedded at build time as raw string literals of a generated header
# (embed_shaders.cmake), so the library needs no files at run time; editing one rebuilds it.
set(ave_render_shaders world.vert world.frag depth.vert depth.frag line.vert line.frag sprite.vert)
set(ave_render_shader_dir ${CMAKE_CURRENT_SOURCE_DIR}/shaders)
set(ave_render_shader_header ${CMAKE_CURRENT_BINARY_DIR}/generated/shader_sources.hpp)
list(TRANSFORM ave_render_shaders PREPEND ${ave_render_shader_dir}/ OUTPUT_VARIABLE ave_render_shader_paths)
list(JOIN ave_render_shaders "|" ave_render_shader_names)
add_custom_command(
  OUTPUT ${ave_render_shader_header}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${ave_render_shader_header} -DSHADER_DIR=${ave_render_shader_dir}
          -DSHADERS=${ave_render_shader_names} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${ave_render_shader_paths} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding the renderer's GLSL shaders"
  VERBATIM)

ave_library(ave_app_render
  SOURCES src/gl_context.cpp src/image.cpp src/scene_renderer.cpp src/atlas_layout.cpp
          src/camera_math.cpp src/shader_program.cpp src/world_geometry.cpp src/projector_slots.cpp
          src/overlays.cpp src/baking.cpp ${ave_render_shader_header}
  PUBLIC_DEPS ave_world_camera ave_world_model Eigen3::Eigen
  PRIVATE_DEPS ave_base_core ave_base_geo PkgConfig::EPOXY PkgConfig::EGL ave_dep_opencv fmt::fmt)
target_include_directories(ave_app_render PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
