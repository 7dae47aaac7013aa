# ave_ingest_store_photos: photos (EXIF/XMP via ave_perception_photo) into the store. Kept apart from ave_ingest_store so
# the store itself depends on nothing photo-specific (the EKF and the daemon write to it too).
ave_library(ave_ingest_store_photos
  SOURCES src/photo_ingest.cpp
  PUBLIC_DEPS ave_ingest_store nlohmann_json::nlohmann_json
  PRIVATE_DEPS ave_perception_photo fmt::fmt)
