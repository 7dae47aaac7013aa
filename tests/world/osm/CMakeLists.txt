# tests for ave_world_osm
ave_add_gtest(test_world_osm
  SOURCES osm_reader_test.cpp real_data_test.cpp overpass_fetch_test.cpp fixture.cpp
  LIBS ave_world_osm nlohmann_json::nlohmann_json fmt::fmt)
