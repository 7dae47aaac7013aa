# Hardware backends, one library per kind of device; each turns a device's own data into
# ave::DeviceMessage (ave/core/device_messages.hpp) for the pipeline in ingest/.
#   framing  AVE's framed device protocol (docs/PROTOCOL.md): codec, and its TCP transport
#   hid      HID report descriptors, the HID Sensors usage page, hidapi devices
#   aoa      Android Open Accessory phones over libusb (handshake, bulk stream, hot-plug)
#   rig      capture rigs: V4L2 and libcamera cameras, gpsd receivers
foreach(sub framing hid aoa rig)
  # While modules are developed in parallel, -DAVE_ONLY_MODULES="framing;pipeline" builds only the
  # listed optional modules (a half-written neighbour then cannot break a configure).
  if(AVE_ONLY_MODULES AND NOT sub IN_LIST AVE_ONLY_MODULES)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
