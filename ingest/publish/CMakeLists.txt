# ave_ingest_publish: the published stream of posed frames (docs/PUBLISH.md): the protocol codec, the
# daemon's server (local socket, optional TCP) and the client the viewer's live mode uses.
ave_library(ave_ingest_publish
  SOURCES src/protocol.cpp src/publisher.cpp src/subscriber.cpp src/socket_util.cpp
  PUBLIC_DEPS ave_base_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog Threads::Threads)
