# tests for ave_fusion_sim; the `ave sim` command is compiled in directly so it is tested
# without the ave program.
ave_add_gtest(test_fusion_sim
  SOURCES test_random.cpp test_trajectory.cpp test_sensors.cpp test_simulator.cpp test_sim_log_io.cpp
          test_sim_command.cpp ${PROJECT_SOURCE_DIR}/ave/cli/sim_command.cpp
  LIBS ave_fusion_sim ave_geo CLI11::CLI11 spdlog::spdlog fmt::fmt)
target_include_directories(test_fusion_sim PRIVATE ${PROJECT_SOURCE_DIR}/ave/cli)
