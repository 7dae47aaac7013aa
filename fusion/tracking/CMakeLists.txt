ave_library(ave_fusion_tracking
  SOURCES src/motion_filter.cpp src/world_tracker.cpp
  PUBLIC_DEPS ave_base_options Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS ave_base_core ave_fusion_assignment)
