# Closed-loop tests of the sensor-fusion stack: the simulator's phone-grade samples, fed in host
# arrival order into PoseEstimator (and OrientationFilter), checked against the simulator's truth.
ave_add_gtest(test_fusion_closed_loop
  SOURCES test_closed_loop.cpp
  LIBS ave_fusion_sim ave_fusion_navigation ave_fusion_orientation ave_fusion_clock ave_base_geo)
