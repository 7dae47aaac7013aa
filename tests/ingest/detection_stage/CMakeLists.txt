if(TARGET ave_ingest_config)
  ave_add_gtest(test_detection_config
    SOURCES detection_config_test.cpp
    LIBS ave_ingest_config ave_fusion_tracking nlohmann_json::nlohmann_json)
endif()
if(TARGET ave_ingest_detection_stage)
  ave_add_gtest(test_detection_stage
    SOURCES detection_stage_test.cpp
    LIBS ave_ingest_detection_stage ave_ingest_store ave_world_camera nlohmann_json::nlohmann_json Threads::Threads)
endif()
