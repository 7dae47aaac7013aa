# ave_fusion_navigation: loosely coupled GNSS/INS (linear KF + RTS smoother), GNSS fixes in W,
# camera extrinsics and frame poses, and the PoseEstimator facade that ties clocks, orientation
# and navigation together.
ave_library(ave_fusion_navigation
  SOURCES src/navigation_filter.cpp src/gnss_world.cpp src/frame_pose.cpp src/pose_estimator.cpp
  PUBLIC_DEPS ave_base_core ave_base_geo ave_fusion_clock ave_fusion_orientation Eigen3::Eigen
  PRIVATE_DEPS fmt::fmt)
