ave_library(ave_world_build
  SOURCES src/world_builder.cpp
  PUBLIC_DEPS ave_world_model ave_world_osm ave_base_geo nlohmann_json::nlohmann_json
  PRIVATE_DEPS ave_world_shape ave_world_mesh ave_world_terrain spdlog::spdlog fmt::fmt)
