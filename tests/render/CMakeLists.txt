# ave_render: offscreen GL (EGL, Mesa llvmpipe here), projection closed loop, goldens, baking,
# and `ave render` through a test driver. Tests skip with the reason when no EGL context can be
# created.
add_executable(ave_render_cli_driver render_cli_driver.cpp ${PROJECT_SOURCE_DIR}/ave/cli/render_command.cpp)
target_include_directories(ave_render_cli_driver PRIVATE ${PROJECT_SOURCE_DIR}/ave/cli)
target_link_libraries(ave_render_cli_driver PRIVATE ave_render ave_scene ave_store ave_world_export ave_geo ave_core
                      CLI11::CLI11 fmt::fmt)
ave_target_defaults(ave_render_cli_driver)

ave_add_gtest(test_render
  SOURCES render_test_support.cpp render_basic_test.cpp projection_test.cpp golden_test.cpp bake_test.cpp
          render_cli_test.cpp
  LIBS ave_render ave_world_export ave_scene ave_store ave_core)
target_compile_definitions(test_render PRIVATE AVE_RENDER_CLI_DRIVER="$<TARGET_FILE:ave_render_cli_driver>")
add_dependencies(test_render ave_render_cli_driver)
