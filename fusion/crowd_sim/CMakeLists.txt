# ave_fusion_crowd_sim: a seeded crowd of people and cars on a built world (Monaco: OSM + SRTM), seen by
# fixed and moving cameras through a stated detector error model, and the placement → world
# tracking → world-coordinate MOT scores run on it (tests, bench_monaco_tracking).
ave_library(ave_fusion_crowd_sim
  SOURCES src/scenario.cpp src/detector_model.cpp src/pipeline.cpp
  PUBLIC_DEPS ave_world_camera ave_world_raycast ave_world_model ave_fusion_placement ave_fusion_tracking ave_fusion_mot Eigen3::Eigen
  PRIVATE_DEPS ave_base_core fmt::fmt)
