# Android Open Accessory phones over libusb: the AOA handshake, hot-plug, and the raw bulk stream.
# Frames are decoded elsewhere (devices/framing); this library moves bytes.
ave_library(ave_devices_aoa
  SOURCES src/aoa_usb.cpp src/aoa_manager.cpp
  PUBLIC_DEPS ave_base_core PkgConfig::LIBUSB
  PRIVATE_DEPS spdlog::spdlog fmt::fmt Threads::Threads)
