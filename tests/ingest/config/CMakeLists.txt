ave_add_gtest(test_daemon_config
  SOURCES daemon_config_test.cpp
  LIBS ave_ingest_config nlohmann_json::nlohmann_json)
