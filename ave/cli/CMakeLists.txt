# The `ave` program: thin; each subcommand parses its options and calls a module.
add_executable(ave main.cpp world_command.cpp demo_command.cpp exif_command.cpp store_command.cpp fusion_command.cpp sim_command.cpp
  render_command.cpp view_command.cpp)
target_link_libraries(ave PRIVATE ave_core ave_world_build ave_world_export ave_world_synth ave_photo ave_ingest_photos ave_store ave_fusion_orientation ave_fusion_sim
  ave_scene ave_render ave_projection ave_viewer ave_ingest_synthetic nlohmann_json::nlohmann_json CLI11::CLI11 spdlog::spdlog fmt::fmt)
ave_target_defaults(ave)
