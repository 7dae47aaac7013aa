ave_add_gtest(test_world_build
  SOURCES world_build_test.cpp
  LIBS ave_world_build ave_world_synth ave_world_mesh ave_world_shape ave_world_terrain GDAL::GDAL)
