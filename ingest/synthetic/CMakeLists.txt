# ave_ingest_synthetic: a simulated phone as device messages (what replay logs, daemon tests and
# benchmarks are made of). GL-free: its photos come from a callback (ave/synthetic renders them).
ave_library(ave_ingest_synthetic
  SOURCES src/synthetic_phone.cpp
  PUBLIC_DEPS ave_world_camera ave_fusion_sim ave_geo ave_core
  PRIVATE_DEPS ave_fusion_navigation ave_dep_opencv fmt::fmt)
