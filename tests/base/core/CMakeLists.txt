ave_add_gtest(test_core SOURCES error_test.cpp LIBS ave_base_core)
ave_add_gtest(test_core_inputs SOURCES input_file_test.cpp LIBS ave_base_core ave_dep_opencv)
