# ave_ingest_synthetic: a simulated phone as device messages (what replay logs, daemon tests and
# benchmarks are made of). GL-free: its photos come from a callback (ave/app/synthetic renders them).
ave_library(ave_ingest_synthetic
  SOURCES src/synthetic_phone.cpp
  PUBLIC_DEPS ave_world_camera ave_fusion_sim ave_base_geo ave_base_core
  PRIVATE_DEPS ave_fusion_navigation ave_dep_opencv fmt::fmt)
