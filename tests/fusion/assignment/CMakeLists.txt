# tests for ave_fusion_assignment
ave_add_gtest(test_fusion_assignment
  SOURCES test_assignment.cpp
  LIBS ave_fusion_assignment)
