# ave_ingest_detection_stage: the daemon's detection stage (posed frames -> detections -> placements ->
# world tracks -> store) on worker threads beside the pipeline; it never stalls ingest.
foreach(dep ave_ingest_pipeline ave_perception_detect ave_fusion_placement ave_fusion_tracking ave_world_raycast ave_world_files)
  if(NOT TARGET ${dep})
    message(STATUS "ave_ingest_detection_stage: not built, ${dep} is not part of this build")
    return()
  endif()
endforeach()

ave_library(ave_ingest_detection_stage
  SOURCES src/detection_stage.cpp
  PUBLIC_DEPS ave_ingest_pipeline ave_perception_detect ave_fusion_placement ave_fusion_tracking ave_world_raycast ave_ingest_store
  PRIVATE_DEPS ave_world_files ave_base_core spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
