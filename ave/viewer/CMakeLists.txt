# The viewer in two libraries:
#   ave_viewer_core  GL-free: camera controller, tour, wall layout, timeline playback, manual
#                    alignment, options (unit-tested without a display)
#   ave_viewer       the GLFW + Dear ImGui window, the projector feed and headless snapshots; the
#                    window's WindowViewer has one file per concern (src/window_viewer.hpp lists
#                    them), its ImGui panels one each in src/panels/
# The core uses render::ViewCamera (scene_renderer.hpp) and links the renderer for it; it makes no
# GL call, so its tests need no display.
ave_library(ave_viewer_core
  SOURCES src/camera_controller.cpp src/tour.cpp src/wall_layout.cpp src/playback.cpp
          src/manual_alignment.cpp src/viewer_options.cpp src/key_bindings.cpp src/track_drawing.cpp
  PUBLIC_DEPS ave_scene ave_render ave_world_camera ave_world_model Eigen3::Eigen
  PRIVATE_DEPS ave_core ave_geo ave_store fmt::fmt)

ave_library(ave_viewer
  SOURCES src/projector_feed.cpp src/snapshots.cpp src/run_viewer.cpp
          src/window.cpp src/window_input.cpp src/window_camera.cpp src/window_overlays.cpp
          src/panels/panels.cpp src/panels/view_panel.cpp src/panels/timeline_panel.cpp
          src/panels/frames_panel.cpp src/panels/alignment_panel.cpp src/panels/tracks_panel.cpp
  PUBLIC_DEPS ave_viewer_core ave_render ave_scene
  PRIVATE_DEPS ave_projection glfw PkgConfig::IMGUI PkgConfig::EPOXY ave_core ave_world_export ave_store spdlog::spdlog fmt::fmt)
# GLFW's and Dear ImGui's headers are third-party: never let their warnings fail our build.
foreach(dep glfw PkgConfig::IMGUI PkgConfig::EPOXY)
  get_target_property(_dirs ${dep} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    target_include_directories(ave_viewer SYSTEM PRIVATE ${_dirs})
  endif()
endforeach()
