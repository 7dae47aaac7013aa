# tests for ave_base_options
ave_add_gtest(test_base_options
  SOURCES options_test.cpp
  LIBS ave_base_options ave_base_core)
