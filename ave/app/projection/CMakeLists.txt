# ave_app_projection: between the renderer and the store: baked projections saved as the store's
# surface textures and loaded back (persistence across sessions).
ave_library(ave_app_projection
  SOURCES src/baked_store.cpp
  PUBLIC_DEPS ave_app_render ave_world_model
  PRIVATE_DEPS ave_base_core ave_app_scene ave_ingest_store spdlog::spdlog)
