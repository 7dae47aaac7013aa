ave_add_gtest(test_world_camera
  SOURCES camera_model_test.cpp
  LIBS ave_world_camera ave_base_geo)
ave_add_gtest(test_world_tsai_camera
  SOURCES tsai_camera_test.cpp
  LIBS ave_world_camera ave_base_core)
