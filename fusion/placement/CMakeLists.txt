# ave_fusion_placement: a detection's ground contact as a ray through the world (WorldRaycaster), its
# 3D position with covariance, and a range cross-check from the box height.
ave_library(ave_fusion_placement
  SOURCES src/placement.cpp
  PUBLIC_DEPS ave_world_camera ave_world_raycast ave_perception_detect Eigen3::Eigen)
