ave_library(ave_world_camera
  SOURCES src/camera_model.cpp src/tsai_camera.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS ave_base_core EXPAT::EXPAT)
