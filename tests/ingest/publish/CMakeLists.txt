ave_add_gtest(test_publish
  SOURCES publish_test.cpp
  LIBS ave_ingest_publish ave_app_scene ave_base_core)
