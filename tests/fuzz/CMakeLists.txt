# libFuzzer targets. Built only with clang and -DAVE_BUILD_FUZZERS=ON; the top-level
# CMakeLists.txt includes this directory when AVE_BUILD_FUZZERS is on (the option is defined here
# too, so configuring this directory alone also works). Run with tests/fuzz/run_fuzzers.sh.
option(AVE_BUILD_FUZZERS "Build the libFuzzer targets (clang only)" OFF)
# ave_add_fuzzer(<name> SOURCES ... LIBS ...)
function(ave_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  # The parser under test lives in the library the target links: instrument that library for
  # coverage (a fuzzer that cannot see its branches fuzzes blind), and only it, so that the rest
  # of the sanitizer tree, whose tests run in the same build, stays uninstrumented and fast.
  foreach(lib ${ARG_LIBS})
    if(TARGET ${lib})
      get_target_property(lib_imported ${lib} IMPORTED)
      if(NOT lib_imported)
        target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
      endif()
    endif()
  endforeach()
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  ave_target_defaults(${name})
endfunction()
if(AVE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AVE_BUILD_FUZZERS needs clang (libFuzzer); got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  ave_add_fuzzer(exif_fuzz SOURCES exif_fuzz.cpp LIBS ave_perception_photo)
  # One fragment per parser of device data (hid.cmake, framing.cmake, mcap.cmake), each calling
  # ave_add_fuzzer for its targets.
  file(GLOB fuzz_fragments CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
  foreach(fragment ${fuzz_fragments})
    include(${fragment})
  endforeach()
endif()
