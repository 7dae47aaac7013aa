# AVE's framed device protocol (docs/PROTOCOL.md): the codec (encoder, streaming decoder, CRC-32C)
# that the USB (Android Open Accessory) and TCP transports share, and the TCP transport itself.
ave_library(ave_devices_framing
  SOURCES src/framing_protocol.cpp src/framing_decoder.cpp src/tcp_device_server.cpp src/tcp_device_client.cpp
  PUBLIC_DEPS ave_base_core Threads::Threads
  PRIVATE_DEPS spdlog::spdlog nlohmann_json::nlohmann_json)
