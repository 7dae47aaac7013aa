# The framed device protocol's streaming decoder (devices/framing, docs/PROTOCOL.md).
ave_add_fuzzer(framing_fuzz SOURCES ${CMAKE_CURRENT_LIST_DIR}/framing_fuzz.cpp LIBS ave_devices_framing)
