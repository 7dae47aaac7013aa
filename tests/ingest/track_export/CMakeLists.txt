# tests for ave_ingest_track_export and `ave track export`
ave_add_gtest(test_track_export
  SOURCES track_export_test.cpp
  LIBS ave_ingest_track_export ave_ingest_store ave_base_geo ave_dep_geographiclib EXPAT::EXPAT nlohmann_json::nlohmann_json)

# `ave track export` is run as the real program.
add_dependencies(test_track_export ave)
target_compile_definitions(test_track_export PRIVATE AVE_TRACK_EXPORT_CLI="$<TARGET_FILE:ave>")
