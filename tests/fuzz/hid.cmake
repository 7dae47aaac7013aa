# HID report descriptors + sensor report decoding (devices/hid). Seed corpus: each file of
# ../shared/data/devices/hid-sensor-descriptors/*.rdesc.bin with one leading 0x00 byte (the
# target's first byte is the length of the report part; see hid_descriptor_fuzz.cpp).
ave_add_fuzzer(hid_descriptor_fuzz SOURCES ${CMAKE_CURRENT_LIST_DIR}/hid_descriptor_fuzz.cpp LIBS ave_devices_hid)
