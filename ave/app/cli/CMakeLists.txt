# The `ave` program: thin; each subcommand parses its options and calls a module.
# The subcommands are one library, compiled once: `ave` (main.cpp) and the tests that run a
# command in process link it.
add_library(ave_app_cli STATIC
  world_command.cpp demo_command.cpp exif_command.cpp store_command.cpp fusion_command.cpp sim_command.cpp
  render_command.cpp view_command.cpp log_command.cpp log_synth_command.cpp
  detect_command.cpp track_mot_command.cpp track_score_command.cpp track_export_command.cpp)
target_include_directories(ave_app_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ave_app_cli
  PUBLIC ave_base_core CLI11::CLI11 spdlog::spdlog fmt::fmt
  PRIVATE ave_world_build ave_world_files ave_world_synth ave_perception_photo ave_ingest_store_photos ave_ingest_store
          ave_fusion_orientation ave_fusion_sim ave_app_scene ave_app_render ave_app_projection ave_app_viewer
          ave_ingest_synthetic ave_app_synthetic ave_ingest_recording ave_ingest_pipeline ave_perception_detect ave_fusion_camera_tracking ave_fusion_mot
          ave_ingest_track_export ave_dep_opencv nlohmann_json::nlohmann_json)
ave_target_defaults(ave_app_cli)
# The demo finds the bundled replay log and the daemon in the trees it was built from.
target_compile_definitions(ave_app_cli PRIVATE AVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" AVE_BINARY_DIR="${PROJECT_BINARY_DIR}")

add_executable(ave main.cpp)
target_link_libraries(ave PRIVATE ave_app_cli)
ave_target_defaults(ave)
add_dependencies(ave aved)
