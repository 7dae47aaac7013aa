ave_add_gtest(test_core SOURCES error_test.cpp LIBS ave_base_core)
