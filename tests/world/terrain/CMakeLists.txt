ave_add_gtest(test_world_terrain SOURCES terrain_test.cpp LIBS ave_world_terrain ave_base_geo GDAL::GDAL)
