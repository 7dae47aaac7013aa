# tests for ave_fusion_sim; the `ave sim` command runs in process from the CLI's library.
ave_add_gtest(test_fusion_sim
  SOURCES test_random.cpp test_trajectory.cpp test_sensors.cpp test_simulator.cpp test_sim_log_io.cpp
          test_sim_command.cpp
  LIBS ave_fusion_sim ave_base_geo ave_app_cli)
