# A two-layer project for the layering check's own test (tests/tools/check_layers_test.sh):
# `ave_low` (layer 0, folder low/) and `ave_high` (layer 1, high/). -DADD_UPWARD_EDGE=ON makes low link high (an up-edge);
# -DADD_PEEK=ON gives high an include path into low's folder without linking low (a peek).
cmake_minimum_required(VERSION 3.25)
project(layers_fixture LANGUAGES C)
option(ADD_UPWARD_EDGE "low links high" OFF)
option(ADD_PEEK "high includes low/ without linking it" OFF)
add_subdirectory(low)
add_subdirectory(high)
if(ADD_UPWARD_EDGE)
  target_link_libraries(ave_low PRIVATE ave_high)
endif()
if(ADD_PEEK)
  target_include_directories(ave_high PRIVATE ${CMAKE_SOURCE_DIR}/low/include)
else()
  target_link_libraries(ave_high PRIVATE ave_low)
endif()
