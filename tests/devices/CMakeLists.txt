foreach(sub framing hid aoa rig)
  # While modules are developed in parallel, -DAVE_ONLY_MODULES="framing;pipeline" builds only the
  # listed optional modules (a half-written neighbour then cannot break a configure).
  if(AVE_ONLY_MODULES AND NOT sub IN_LIST AVE_ONLY_MODULES)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
