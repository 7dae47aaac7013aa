ave_library(ave_app_scene
  SOURCES src/posed_frame.cpp src/store_frames.cpp src/queue_source.cpp src/timeline.cpp
          src/opensfm.cpp src/surface_textures.cpp src/live_source.cpp src/track_overlay.cpp
  PUBLIC_DEPS ave_world_camera ave_world_model ave_base_geo ave_ingest_publish
  PRIVATE_DEPS ave_base_core ave_ingest_store ave_dep_geographiclib ave_dep_opencv nlohmann_json::nlohmann_json
               fmt::fmt spdlog::spdlog)
