ave_library(ave_world_terrain
  SOURCES src/terrain.cpp src/terrain_grid.cpp src/terrain_mesh.cpp
  PUBLIC_DEPS ave_world_model ave_base_geo
  PRIVATE_DEPS GDAL::GDAL)
