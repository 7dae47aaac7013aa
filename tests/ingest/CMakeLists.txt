ave_add_gtest(test_ingest_synthetic
  SOURCES synthetic_session_test.cpp
  LIBS ave_ingest_synthetic ave_render ave_scene ave_store ave_world_build ave_world_synth)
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
