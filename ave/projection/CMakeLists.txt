# ave_projection: between the renderer and the store: baked projections saved as the store's
# surface textures and loaded back (persistence across sessions).
ave_library(ave_projection
  SOURCES src/baked_store.cpp
  PUBLIC_DEPS ave_render ave_world_model
  PRIVATE_DEPS ave_core ave_scene ave_store spdlog::spdlog)
