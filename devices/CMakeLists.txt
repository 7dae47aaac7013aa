# Hardware backends, one library per kind of device; each turns a device's own data into
# ave::DeviceMessage (ave/base/core/device_messages.hpp) for the pipeline in ingest/.
#   framing  AVE's framed device protocol (docs/PROTOCOL.md): codec, and its TCP transport
#   hid      HID report descriptors, the HID Sensors usage page, hidapi devices
#   aoa      Android Open Accessory phones over libusb (handshake, bulk stream, hot-plug)
#   rig      capture rigs: V4L2 and libcamera cameras, gpsd receivers
ave_add_optional_modules(framing hid aoa rig)
