ave_library(ave_geo
  SOURCES src/world_frame.cpp src/geoid.cpp
  PUBLIC_DEPS ave_core Eigen3::Eigen
  PRIVATE_DEPS ave_dep_geographiclib GDAL::GDAL)
