ave_library(ave_fusion_camera_tracking
  SOURCES src/camera_tracking.cpp
  PUBLIC_DEPS ave_perception_detect ave_fusion_placement ave_fusion_tracking ave_world_raycast ave_dep_opencv_dnn nlohmann_json::nlohmann_json
  PRIVATE_DEPS ave_base_core spdlog::spdlog)
