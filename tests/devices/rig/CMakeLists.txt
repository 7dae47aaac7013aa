ave_add_gtest(test_devices_rig
  SOURCES fake_v4l2.cpp v4l2_camera_test.cpp v4l2_kernel_test.cpp jpeg_test.cpp libcamera_test.cpp
          gnss_convert_test.cpp gpsd_test.cpp
  LIBS ave_devices_rig ave_dep_opencv)
