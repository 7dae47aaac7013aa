# The probe stands in for aved under a real systemd manager (service_test.cpp).
add_executable(ave_service_probe service_probe.cpp)
target_link_libraries(ave_service_probe PRIVATE ave_ingest_service)
ave_target_defaults(ave_service_probe)

ave_add_gtest(test_service
  SOURCES service_test.cpp
  LIBS ave_ingest_service ave_ingest_config ave_base_core)
add_dependencies(test_service ave_service_probe)
target_compile_definitions(test_service PRIVATE
  AVE_SERVICE_PROBE="$<TARGET_FILE:ave_service_probe>")
