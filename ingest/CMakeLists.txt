# The daemon pipeline: sources, queues, recording, storage.
#   store      the SQLite store every part of AVE writes to and reads from
#   synthetic  a simulated phone session (simulator, PoseEstimator, synthetic camera) into the store
#   recording  MCAP replay logs: writer, reader, recovery, AVE's channels
#   config     the daemon's configuration file, validated
#   service    systemd integration (sd_notify READY/STATUS/WATCHDOG)
#   publish    the published stream of posed frames (local socket, optional TCP) and its client
#   pipeline   sources -> bounded queues -> fusion -> store, recorder, publisher; aved
#   detection  posed frames -> detections, placements, world tracks (worker threads, never stalls ingest)
add_subdirectory(store)
add_subdirectory(synthetic)
ave_add_optional_modules(recording config service publish pipeline detection_stage)
add_subdirectory(track_export)
