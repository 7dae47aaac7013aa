# ave_fusion_orientation: error-state Kalman filter for attitude and gyro bias (gyro, accel, mag),
# and the BROAD benchmark reader/metric (broad.hpp) that `ave fusion broad` and the tests use.
# The filter is one file per concern (src/orientation_filter_impl.hpp lists them).
ave_library(ave_fusion_orientation
  SOURCES src/orientation_filter.cpp
          src/reorder_buffer.cpp
          src/sample_screen.cpp
          src/rest_detector.cpp
          src/accelerometer_update.cpp
          src/linear_acceleration.cpp
          src/magnetometer_update.cpp
          src/magnetic_reference.cpp
          src/hard_iron_calibration.cpp
          src/orientation_smoother.cpp
          src/broad.cpp
  PUBLIC_DEPS ave_base_core ave_base_options Eigen3::Eigen)
