# The GTX geoid grid is parsed directly (its format is a 40-byte header and raw floats), so
# the module needs GeographicLib only, not GDAL.
ave_library(ave_base_geo
  SOURCES src/world_frame.cpp src/geoid.cpp src/magnetic_model.cpp
  PUBLIC_DEPS ave_base_core Eigen3::Eigen
  PRIVATE_DEPS ave_dep_geographiclib)
