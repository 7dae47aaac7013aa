# tests for ave_perception_photo. test_photo links Exiv2 itself to write synthetic fixtures in memory.
ave_add_gtest(test_photo
  SOURCES photo_synthetic_test.cpp photo_corpus_test.cpp photo_heic_test.cpp
  LIBS ave_perception_photo exiv2lib nlohmann_json::nlohmann_json fmt::fmt)
