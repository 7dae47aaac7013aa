# ave_fusion_orientation: error-state Kalman filter for attitude and gyro bias (gyro, accel, mag),
# and the BROAD benchmark reader/metric (broad.hpp) that `ave fusion broad` and the tests use.
ave_library(ave_fusion_orientation
  SOURCES src/orientation_filter.cpp src/broad.cpp
  PUBLIC_DEPS ave_core Eigen3::Eigen)
