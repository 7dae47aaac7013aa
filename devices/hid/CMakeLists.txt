# HID sensor hubs: report-descriptor parser, HID Sensors usage page mapping, hidapi devices.
ave_library(ave_devices_hid
  SOURCES src/hid_descriptor.cpp src/hid_sensors.cpp src/hid_device.cpp
  PUBLIC_DEPS ave_base_core
  PRIVATE_DEPS PkgConfig::HIDAPI spdlog::spdlog fmt::fmt)
