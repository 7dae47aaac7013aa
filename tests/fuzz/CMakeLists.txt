# libFuzzer targets. Built only with clang and -DAVE_BUILD_FUZZERS=ON; the top-level
# CMakeLists.txt includes this directory when AVE_BUILD_FUZZERS is on (the option is defined here
# too, so configuring this directory alone also works). Run with tests/fuzz/run_exif_fuzz.sh.
option(AVE_BUILD_FUZZERS "Build the libFuzzer targets (clang only)" OFF)
if(AVE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AVE_BUILD_FUZZERS needs clang (libFuzzer); got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_executable(exif_fuzz exif_fuzz.cpp)
  target_link_libraries(exif_fuzz PRIVATE ave_photo)
  target_compile_options(exif_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(exif_fuzz PRIVATE -fsanitize=fuzzer)
  ave_target_defaults(exif_fuzz)
endif()
