ave_library(ave_world_model
  SOURCES src/geometry.cpp src/osm_id.cpp src/building_shape.cpp
  PUBLIC_DEPS ave_base_core Eigen3::Eigen)
