# ave_world_files: binary glTF 2.0 (for people and other tools) and the compact world cache
# (for the viewer), both written atomically.
ave_library(ave_world_files
  SOURCES src/gltf_export.cpp src/world_cache.cpp
  PUBLIC_DEPS ave_world_model
  PRIVATE_DEPS ZLIB::ZLIB fmt::fmt)
