include(GoogleTest)

# ave_add_gtest(<name> SOURCES ... LIBS ...): one GoogleTest executable, its tests discovered
# into CTest. A test that calls GTEST_SKIP() (e.g. ../shared absent) is reported as skipped.
function(ave_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} ave_test_support GTest::gtest_main GTest::gmock)
  ave_target_defaults(${name})
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
               ENVIRONMENT "AVE_BINARY_DIR=${PROJECT_BINARY_DIR}")
endfunction()

add_library(ave_test_support STATIC support/test_support.cpp)
target_include_directories(ave_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(ave_test_support PUBLIC ave_core GTest::gtest)
target_compile_definitions(ave_test_support PRIVATE AVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
ave_target_defaults(ave_test_support)

add_subdirectory(core)
add_subdirectory(geo)
add_subdirectory(world/osm)
add_subdirectory(world/shape)
add_subdirectory(world/mesh)
add_subdirectory(world/terrain)
add_subdirectory(world/export)
add_subdirectory(world/build)
add_subdirectory(world/camera)
add_subdirectory(photo)
add_subdirectory(fusion/clock)
add_subdirectory(fusion/orientation)
add_subdirectory(fusion/navigation)
add_subdirectory(fusion/sim)
add_subdirectory(fusion/closed_loop)
add_subdirectory(store)
add_subdirectory(devices)
add_subdirectory(ingest)
add_subdirectory(scene)
add_subdirectory(render)
add_subdirectory(viewer)
add_subdirectory(cli)
