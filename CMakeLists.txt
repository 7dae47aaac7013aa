cmake_minimum_required(VERSION 3.25)
project(ave VERSION 0.1.0 DESCRIPTION "Augmented Virtual Environment" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(AVE_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (on in CI)" OFF)
option(AVE_BUILD_TESTS "Build the GoogleTest suites" ON)
option(AVE_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(AVE_BUILD_FUZZERS "Build the libFuzzer targets (clang only; tests/fuzz/run_fuzzers.sh)" OFF)
set(AVE_ONLY_MODULES "" CACHE STRING "Build only these optional modules of devices/ and ingest/ (empty: all)")
set(AVE_SANITIZERS "" CACHE STRING "Comma-separated -fsanitize= list, e.g. address,undefined")
# CI's clean builds compile each target's sources in batches, parsing the heavy third-party headers
# (Eigen, nlohmann/json, GoogleTest, CLI11, OpenCV, GDAL) once per batch instead of once per file.
# Off by default: a developer's one-line edit then recompiles one file, not its batch.
option(AVE_UNITY_BUILD "Compile each target's sources in batches (CI's clean builds)" OFF)
set(AVE_UNITY_BATCH_SIZE 8 CACHE STRING "Sources per batch when AVE_UNITY_BUILD is on")
if(AVE_UNITY_BUILD)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE ${AVE_UNITY_BATCH_SIZE})
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(AveTargets)
include(AveDependencies)

# Libraries depend downward only: core (types, time, errors) and geo at the bottom,
# the GL-free world model and photo metadata above them, ingest (store) above those,
# the command-line program on top.
add_subdirectory(ave/base/core)
add_subdirectory(ave/base/geo)
add_subdirectory(ave/base/options)
add_subdirectory(ave/world)
add_subdirectory(ave/perception/photo)
add_subdirectory(ave/perception/detect)
add_subdirectory(fusion)
# Hardware backends (hidapi, libusb, V4L2, libcamera, gpsd) into device messages.
add_subdirectory(devices)
add_subdirectory(ingest)
# What people look at: posed frames for the viewer (GL-free), the OpenGL renderer, the viewer.
add_subdirectory(ave/app/scene)
add_subdirectory(ave/app/render)
add_subdirectory(ave/app/synthetic)
add_subdirectory(ave/app/projection)
add_subdirectory(ave/app/viewer)
add_subdirectory(ave/app/cli)

if(AVE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AVE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(AVE_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
