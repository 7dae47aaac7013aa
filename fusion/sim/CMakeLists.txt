# ave_fusion_sim: trajectories, per-sensor simulators (gyro, accel, mag, GNSS, camera timing),
# device/host clocks, ground truth, and the CSV sim-log format (FORMAT.md).
ave_library(ave_fusion_sim
  SOURCES src/random.cpp src/trajectory.cpp src/sensors.cpp src/simulator.cpp src/sim_log_io.cpp
  PUBLIC_DEPS ave_base_core ave_base_geo Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json fmt::fmt)
