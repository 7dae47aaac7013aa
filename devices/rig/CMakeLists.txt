# Capture rigs: V4L2 and libcamera cameras, gpsd GNSS receivers -> ave::DeviceMessage.
# libcamera's and libgps's include dirs come from imported targets, so they are -isystem: their
# headers' warnings never fail the build.
ave_library(ave_devices_rig
  SOURCES src/rig_common.cpp src/v4l2_io_linux.cpp src/v4l2_camera.cpp src/libcamera_camera.cpp
          src/gnss_convert.cpp src/gpsd_client.cpp
  PUBLIC_DEPS ave_base_core Threads::Threads
  PRIVATE_DEPS ave_dep_opencv PkgConfig::LIBCAMERA PkgConfig::LIBGPS spdlog::spdlog fmt::fmt)
