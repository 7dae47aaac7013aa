ave_add_gtest(test_world_camera
  SOURCES camera_model_test.cpp
  LIBS ave_world_camera ave_geo)
