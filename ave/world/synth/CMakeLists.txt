ave_library(ave_world_synth
  SOURCES src/synth_town.cpp
  PUBLIC_DEPS ave_base_geo
  PRIVATE_DEPS ave_base_core GDAL::GDAL fmt::fmt)
