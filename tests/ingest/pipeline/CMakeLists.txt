if(NOT TARGET ave_ingest_pipeline)
  return()
endif()
ave_add_gtest(test_pipeline
  SOURCES pipeline_core_test.cpp input_queue_test.cpp live_pipeline_test.cpp replay_test.cpp
  LIBS ave_ingest_pipeline ave_ingest_recording ave_ingest_synthetic ave_ingest_store ave_base_geo Threads::Threads)
ave_add_gtest(test_aved
  SOURCES aved_test.cpp
  LIBS ave_ingest_pipeline ave_devices_framing ave_ingest_publish ave_ingest_synthetic ave_ingest_store nlohmann_json::nlohmann_json Threads::Threads)
add_dependencies(test_aved aved)
ave_add_gtest(test_replay_logs
  SOURCES replay_logs_test.cpp
  LIBS ave_ingest_store Eigen3::Eigen nlohmann_json::nlohmann_json)
add_dependencies(test_replay_logs aved)
