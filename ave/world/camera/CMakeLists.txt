ave_library(ave_world_camera
  SOURCES src/camera_model.cpp
  PUBLIC_DEPS Eigen3::Eigen)
