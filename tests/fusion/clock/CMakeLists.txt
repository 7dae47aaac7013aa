# tests for ave_fusion_clock
ave_add_gtest(test_fusion_clock
  SOURCES test_clock_model.cpp test_key_value_text.cpp
  LIBS ave_fusion_clock)
