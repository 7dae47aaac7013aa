# ave_ingest_synthetic: a simulated phone session (fusion simulator + PoseEstimator + the
# synthetic camera) into the store, for the demo and as a session with known answers; and a
# simulated phone as device messages (what replay logs, daemon tests and benchmarks are made of).
ave_library(ave_ingest_synthetic
  SOURCES src/synthetic_session.cpp src/synthetic_phone.cpp
  PUBLIC_DEPS ave_world_model ave_world_camera ave_fusion_sim ave_geo ave_core
  PRIVATE_DEPS ave_store ave_scene ave_render ave_fusion_navigation ave_dep_opencv fmt::fmt spdlog::spdlog)
