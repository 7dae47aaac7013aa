# The viewer, GL-free: camera controller, wall layout, tour, timeline playback.
ave_add_gtest(test_viewer_core
  SOURCES camera_controller_test.cpp wall_tour_test.cpp playback_test.cpp track_drawing_test.cpp
  LIBS ave_app_viewer ave_app_scene ave_base_core)

# With a store and OpenGL: manual alignment saved to the store, the window under a private Xvfb,
# headless snapshots, the `ave view` command, live mode fed by a Publisher (viewer_live_test.cpp).
# lsan.supp (Mesa/X/LLVM leaks at exit) is compiled into the binary: see lsan_suppressions.cpp.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp _ave_viewer_lsan)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/viewer_lsan_suppressions.inc
     CONTENT "R\"lsan(@_ave_viewer_lsan@)lsan\"\n" @ONLY)
ave_add_gtest(test_viewer
  SOURCES manual_alignment_test.cpp viewer_gl_test.cpp viewer_live_test.cpp viewer_tracks_test.cpp lsan_suppressions.cpp
  LIBS ave_app_viewer ave_app_render ave_app_scene ave_ingest_publish ave_ingest_store ave_world_files ave_base_geo ave_base_core)
target_compile_definitions(test_viewer PRIVATE AVE_CLI_PATH="$<TARGET_FILE:ave>")
target_include_directories(test_viewer PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
