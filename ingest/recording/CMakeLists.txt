# MCAP replay logs (https://mcap.dev/spec): a writer and reader of the container written to the
# published specification, recovery of logs cut short by a crash, and AVE's channels (one per
# device and stream, JSON with JSON Schemas so Foxglove shows them). docs/RECORDING.md.
ave_library(ave_ingest_recording
  SOURCES src/crc32.cpp src/compression.cpp src/file_source.cpp src/mcap_writer.cpp src/mcap_reader.cpp src/recover.cpp
          src/base64.cpp src/device_json.cpp src/device_log.cpp
  PUBLIC_DEPS ave_base_core
  PRIVATE_DEPS ZLIB::ZLIB OpenSSL::Crypto PkgConfig::ZSTD PkgConfig::LZ4 nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)
target_compile_definitions(ave_ingest_recording PRIVATE AVE_RECORDING_VERSION="${PROJECT_VERSION}")
