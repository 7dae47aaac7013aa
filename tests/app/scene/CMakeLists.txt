ave_add_gtest(test_scene
  SOURCES timeline_test.cpp store_frames_test.cpp surface_textures_test.cpp opensfm_test.cpp track_overlay_test.cpp
  LIBS ave_app_scene ave_ingest_store ave_base_geo)
