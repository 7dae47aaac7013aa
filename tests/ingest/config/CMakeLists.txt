ave_add_gtest(test_daemon_config
  SOURCES daemon_config_test.cpp
  LIBS ave_ingest_config nlohmann_json::nlohmann_json)

ave_add_gtest(test_config_docs
  SOURCES option_tables_test.cpp
  LIBS ave_base_options ave_fusion_clock ave_fusion_navigation ave_ingest_config)
