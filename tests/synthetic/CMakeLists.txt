ave_add_gtest(test_synthetic
  SOURCES synthetic_session_test.cpp
  LIBS ave_synthetic ave_render ave_scene ave_store ave_world_build ave_world_synth)
