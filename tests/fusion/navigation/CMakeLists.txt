# tests for ave_fusion_navigation
ave_add_gtest(test_fusion_navigation
  SOURCES test_navigation_filter.cpp test_frame_pose.cpp test_pose_estimator.cpp
  LIBS ave_fusion_navigation)
