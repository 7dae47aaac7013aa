# The daemon pipeline: sources, queues, recording, storage.
#   store      the SQLite store every part of AVE writes to and reads from
#   synthetic  a simulated phone session (simulator, PoseEstimator, synthetic camera) into the store
#   recording  MCAP replay logs: writer, reader, recovery, AVE's channels
#   config     the daemon's configuration file, validated
#   service    systemd integration (sd_notify READY/STATUS/WATCHDOG)
#   publish    the published stream of posed frames (local socket, optional TCP) and its client
#   pipeline   sources -> bounded queues -> fusion -> store, recorder, publisher; aved
add_subdirectory(store)
add_subdirectory(synthetic)
foreach(sub recording config service publish pipeline)
  # While modules are developed in parallel, -DAVE_ONLY_MODULES="framing;pipeline" builds only the
  # listed optional modules (a half-written neighbour then cannot break a configure).
  if(AVE_ONLY_MODULES AND NOT sub IN_LIST AVE_ONLY_MODULES)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
