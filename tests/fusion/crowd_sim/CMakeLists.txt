ave_add_gtest(test_fusion_crowd_sim
  SOURCES crowd_sim_test.cpp
  LIBS ave_crowd_sim ave_world_build ave_world_raycast ave_placement ave_tracking ave_mot)
