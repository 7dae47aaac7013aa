# The umockdev tests need libumockdev-preload.so in LD_PRELOAD; aoa_test_main.cpp re-executes the
# test binary with it (and tells ASan that the preload library comes first on purpose).
ave_add_gtest(test_devices_aoa
  SOURCES aoa_test_main.cpp usb_emulator.cpp aoa_usb_test.cpp aoa_manager_test.cpp
  LIBS ave_devices_aoa PkgConfig::UMOCKDEV PkgConfig::LIBUSB Threads::Threads)
target_compile_definitions(test_devices_aoa PRIVATE
  AVE_UMOCKDEV_PRELOAD="libumockdev-preload.so.0")
