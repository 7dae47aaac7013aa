ave_add_gtest(test_ingest_synthetic
  SOURCES synthetic_session_test.cpp
  LIBS ave_ingest_synthetic ave_render ave_scene ave_store ave_world_build ave_world_synth)
foreach(sub recording config service pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
