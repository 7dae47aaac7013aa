ave_add_gtest(test_world_export
  SOURCES test_gltf_export.cpp test_world_cache.cpp synthetic_world.cpp
  LIBS ave_world_files TinyGLTF::TinyGLTF ZLIB::ZLIB)
