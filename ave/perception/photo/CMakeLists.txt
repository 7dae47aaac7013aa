# ave_perception_photo: photo metadata (EXIF and XMP through Exiv2 0.27; HEIF EXIF through libheif when
# Exiv2 cannot read it) and pinhole intrinsics.
ave_library(ave_perception_photo
  SOURCES src/photo_metadata.cpp src/intrinsics.cpp src/exif_time.cpp src/exif_json.cpp src/heif_exif.cpp
  PUBLIC_DEPS ave_base_core nlohmann_json::nlohmann_json
  PRIVATE_DEPS exiv2lib fmt::fmt)
if(TARGET heif)
  target_link_libraries(ave_perception_photo PRIVATE heif)
  target_compile_definitions(ave_perception_photo PRIVATE AVE_PHOTO_HAVE_LIBHEIF=1)
endif()
