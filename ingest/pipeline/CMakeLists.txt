# ave_ingest_pipeline: the daemon's processing (PipelineCore: record, register, fuse, store, publish),
# the bounded queues between device threads and the pipeline thread, the recorder and publisher
# sinks, replay of a recorded log, and store digests. `aved` is the daemon program.
foreach(dep ave_ingest_recording ave_ingest_publish ave_ingest_config ave_ingest_service ave_devices_framing ave_devices_aoa ave_devices_hid
            ave_devices_rig)
  if(NOT TARGET ${dep})
    message(STATUS "ave_ingest_pipeline and aved: not built, ${dep} is not part of this build")
    return()
  endif()
endforeach()

ave_library(ave_ingest_pipeline
  SOURCES src/input_queue.cpp src/pipeline_core.cpp src/live_pipeline.cpp src/store_digest.cpp
          src/session_description.cpp src/recording_sink.cpp src/replay.cpp src/publish_sink.cpp
  PUBLIC_DEPS ave_base_core ave_ingest_store ave_fusion_navigation ave_fusion_clock ave_ingest_recording ave_ingest_publish
  PRIVATE_DEPS ave_base_geo ave_dep_geographiclib SQLite::SQLite3 fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)

add_executable(aved src/aved_main.cpp src/aved_run.cpp src/device_sources.cpp)
target_link_libraries(aved PRIVATE ave_ingest_pipeline ave_ingest_config ave_ingest_service ave_devices_framing ave_devices_aoa
                                   ave_devices_hid ave_devices_rig ave_world_files
                                   ave_base_geo ave_ingest_store CLI11::CLI11 fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(aved PRIVATE AVE_VERSION="${PROJECT_VERSION}")
# The detection stage (ingest/detection_stage, added after this directory) when it is part of the build.
target_link_libraries(aved PRIVATE $<TARGET_NAME_IF_EXISTS:ave_ingest_detection_stage>)
target_compile_definitions(aved PRIVATE AVE_HAVE_DETECTION=$<TARGET_EXISTS:ave_ingest_detection_stage>)
ave_target_defaults(aved)
