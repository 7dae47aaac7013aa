# ave_ingest_store: the SQLite store every part of AVE writes to and reads from, with content-addressed
# images beside the database.
ave_library(ave_ingest_store
  SOURCES src/store.cpp src/schema.cpp src/sqlite.cpp src/sha256.cpp src/world_records.cpp
  PUBLIC_DEPS ave_base_core ave_world_model nlohmann_json::nlohmann_json
  PRIVATE_DEPS SQLite::SQLite3 OpenSSL::Crypto fmt::fmt)

if(TARGET ave_perception_photo)
  add_subdirectory(photos)
else()
  message(STATUS "ave_perception_photo is not defined yet: ave_ingest_store_photos is not built")
endif()
