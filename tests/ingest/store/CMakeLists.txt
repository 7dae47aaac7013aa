# tests for ave_ingest_store (and ave_ingest_store_photos when ave_perception_photo is built)
set(_store_test_sources test_sha256.cpp test_store.cpp)
set(_store_test_libs ave_ingest_store SQLite::SQLite3 nlohmann_json::nlohmann_json)
if(TARGET ave_ingest_store_photos)
  list(APPEND _store_test_sources jpeg_fixture.cpp test_photo_ingest.cpp test_crash.cpp test_full_disk.cpp test_store_cli.cpp)
  list(APPEND _store_test_libs ave_ingest_store_photos)
endif()
ave_add_gtest(test_store SOURCES ${_store_test_sources} LIBS ${_store_test_libs})

if(TARGET ave_ingest_store_photos)
  # The process the crash test kills with SIGKILL: ingests a directory, printing "done ..." after
  # each commit.
  add_executable(ingest_victim ingest_victim.cpp)
  target_link_libraries(ingest_victim PRIVATE ave_ingest_store_photos ave_ingest_store)
  ave_target_defaults(ingest_victim)
  add_dependencies(test_store ingest_victim)
  target_compile_definitions(test_store PRIVATE AVE_INGEST_VICTIM="$<TARGET_FILE:ingest_victim>")
endif()

if(TARGET ave_ingest_store_photos)
  # `ave ingest` and `ave db` are run as the real program.
  add_dependencies(test_store ave)
  target_compile_definitions(test_store PRIVATE AVE_STORE_CLI="$<TARGET_FILE:ave>")
endif()
