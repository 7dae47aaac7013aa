# tests for ave_fusion_mot
ave_add_gtest(test_fusion_mot
  SOURCES test_mot_file.cpp test_mot_metrics.cpp
  LIBS ave_fusion_mot ave_base_core)
