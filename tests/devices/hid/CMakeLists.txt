ave_add_gtest(test_devices_hid
  SOURCES test_hid_descriptor.cpp test_hid_sensors.cpp test_hid_device.cpp
  LIBS ave_devices_hid PkgConfig::UMOCKDEV)
