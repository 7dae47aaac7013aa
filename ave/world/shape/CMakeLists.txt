# ave_world_shape: Simple 3D Buildings tags -> BuildingShape (heights, roof, colours, materials).
ave_library(ave_world_shape
  SOURCES src/parse.cpp src/colour_names.cpp src/building_types.cpp src/interpret.cpp
  PUBLIC_DEPS ave_world_model)
