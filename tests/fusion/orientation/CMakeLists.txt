# tests for ave_fusion_orientation
ave_add_gtest(test_fusion_orientation
  SOURCES test_orientation_filter.cpp test_broad.cpp
  LIBS ave_fusion_orientation ave_base_geo Threads::Threads)

# Development tool (not a test): BROAD errors for a set of trials and an options file.
add_executable(broad_eval broad_eval.cpp)
target_link_libraries(broad_eval PRIVATE ave_fusion_orientation)
ave_target_defaults(broad_eval)
