# tests for ave_world_shape
ave_add_gtest(test_world_shape
  SOURCES test_parsers.cpp test_interpret.cpp
  LIBS ave_world_shape)
