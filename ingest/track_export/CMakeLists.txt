# ave_ingest_track_export: the store's tracks as Cursor-on-Target events (ATAK/WinTAK) and RFC 7946
# GeoJSON; docs/EXPORT.md. The CLI is ave/app/cli/track_export_command.cpp.
ave_library(ave_ingest_track_export
  SOURCES src/load.cpp src/geodesy.cpp src/text.cpp src/cot.cpp src/geojson.cpp
  PUBLIC_DEPS ave_ingest_store ave_base_geo ave_base_core nlohmann_json::nlohmann_json
  PRIVATE_DEPS fmt::fmt spdlog::spdlog)
