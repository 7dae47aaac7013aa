# The viewer: the GLFW + Dear ImGui window, the projector feed and headless snapshots, and the
# GL-free parts it drives (camera controller, tour, wall layout, timeline playback, manual
# alignment, options, key bindings, track drawing), which make no GL call so their tests need no
# display. The window's WindowViewer has one file per concern (src/window_viewer.hpp lists them),
# its ImGui panels one each in src/panels/.
ave_library(ave_app_viewer
  SOURCES src/camera_controller.cpp src/tour.cpp src/wall_layout.cpp src/playback.cpp
          src/manual_alignment.cpp src/viewer_options.cpp src/key_bindings.cpp src/track_drawing.cpp
          src/projector_feed.cpp src/snapshots.cpp src/run_viewer.cpp
          src/window.cpp src/window_input.cpp src/window_camera.cpp src/window_overlays.cpp
          src/panels/panels.cpp src/panels/view_panel.cpp src/panels/timeline_panel.cpp
          src/panels/frames_panel.cpp src/panels/alignment_panel.cpp src/panels/tracks_panel.cpp
  PUBLIC_DEPS ave_app_scene ave_app_render ave_world_camera ave_world_model Eigen3::Eigen
  PRIVATE_DEPS ave_app_projection glfw PkgConfig::IMGUI PkgConfig::EPOXY ave_base_core ave_base_geo
               ave_world_files ave_ingest_store spdlog::spdlog fmt::fmt)
foreach(dep glfw PkgConfig::IMGUI PkgConfig::EPOXY)
  get_target_property(_dirs ${dep} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    target_include_directories(ave_app_viewer SYSTEM PRIVATE ${_dirs})
  endif()
endforeach()
