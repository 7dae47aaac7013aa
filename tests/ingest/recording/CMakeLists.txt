ave_add_gtest(test_recording
  SOURCES mcap_layout_test.cpp mcap_roundtrip_test.cpp mcap_robustness_test.cpp device_log_test.cpp
          recording_test_util.cpp
  LIBS ave_ingest_recording nlohmann_json::nlohmann_json fmt::fmt)
