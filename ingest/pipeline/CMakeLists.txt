# ave_pipeline: the daemon's processing (PipelineCore: record, register, fuse, store, publish),
# the bounded queues between device threads and the pipeline thread, and store digests.
ave_library(ave_pipeline
  SOURCES src/input_queue.cpp src/pipeline_core.cpp src/live_pipeline.cpp src/store_digest.cpp
  PUBLIC_DEPS ave_core ave_store ave_fusion_navigation ave_fusion_clock
  PRIVATE_DEPS ave_geo ave_dep_geographiclib SQLite::SQLite3 fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
