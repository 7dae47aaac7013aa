ave_add_gtest(test_fusion_placement
  SOURCES placement_test.cpp
  LIBS ave_fusion_placement ave_world_raycast ave_world_camera)
