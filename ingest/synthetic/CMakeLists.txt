# ave_ingest_synthetic: a simulated phone session (fusion simulator + PoseEstimator + the
# synthetic camera) into the store, for the demo and as a session with known answers.
ave_library(ave_ingest_synthetic
  SOURCES src/synthetic_session.cpp
  PUBLIC_DEPS ave_world_model ave_fusion_sim
  PRIVATE_DEPS ave_core ave_store ave_scene ave_render ave_fusion_navigation ave_geo ave_dep_opencv fmt::fmt spdlog::spdlog)
