ave_add_gtest(test_publish
  SOURCES publish_test.cpp
  LIBS ave_publish ave_scene ave_core)
