# ave_app_render: offscreen GL (EGL, Mesa llvmpipe here), projection closed loop, goldens, baking,
# and `ave render` through the real `ave` program. Tests skip with the reason when no EGL context can be
# created.
ave_add_gtest(test_render
  SOURCES render_test_support.cpp render_basic_test.cpp projection_test.cpp golden_test.cpp bake_test.cpp
          render_cli_test.cpp track_render_test.cpp
  LIBS ave_app_render ave_app_viewer ave_world_build ave_world_synth ave_world_files ave_app_scene ave_ingest_store ave_base_core)
target_compile_definitions(test_render PRIVATE AVE_CLI_PROGRAM="$<TARGET_FILE:ave>")
add_dependencies(test_render ave)
