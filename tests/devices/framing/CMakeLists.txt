ave_add_gtest(test_devices_framing
  SOURCES framing_codec_test.cpp framing_corruption_test.cpp tcp_device_test.cpp
  LIBS ave_devices_framing ZLIB::ZLIB)
target_compile_definitions(test_devices_framing PRIVATE AVE_PROTOCOL_DOC="${PROJECT_SOURCE_DIR}/docs/PROTOCOL.md")
