# tests for ave_fusion_clock
ave_add_gtest(test_fusion_clock
  SOURCES test_clock_model.cpp test_clock_options.cpp
  LIBS ave_fusion_clock)
