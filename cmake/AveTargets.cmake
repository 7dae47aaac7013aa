# Shared compile settings for every AVE target.

# -Wnull-dereference is left out and -Wrestrict turned off: GCC 12 at -O3 reports both falsely
# inside libstdc++ (stream iterators; "literal" + std::string, GCC bug 105329).
set(AVE_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
    -Wimplicit-fallthrough)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND AVE_WARNING_FLAGS -Wno-restrict)
  # GCC 12 reports members a designated initializer leaves to their defaults as "missing"
  # (options specs name only what they set: {.unit = "ns", .min = 1}); clang does not.
  list(APPEND AVE_WARNING_FLAGS -Wno-missing-field-initializers)
  # GCC warns when a class outside the main file has a member of a type in an anonymous namespace,
  # since a header's class would then differ between TUs; a unity batch #includes each .cpp into
  # one generated main file, where that cannot happen.
  if(AVE_UNITY_BUILD)
    list(APPEND AVE_WARNING_FLAGS -Wno-subobject-linkage)
  endif()
endif()

# lld links the large test executables several times faster than GNU ld (both compilers).
option(AVE_USE_LLD "Link with lld when it is installed" ON)
if(AVE_USE_LLD)
  find_program(AVE_LLD_PROGRAM ld.lld)
  if(AVE_LLD_PROGRAM)
    add_link_options(-fuse-ld=lld)
  endif()
endif()

if(AVE_SANITIZERS)
  add_compile_options(-fsanitize=${AVE_SANITIZERS} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${AVE_SANITIZERS})
endif()

# ave_target_defaults(<target>): warnings (as errors when asked) for AVE's own code only;
# third-party headers are included as SYSTEM so their warnings never fail our build.
function(ave_target_defaults target)
  target_compile_options(${target} PRIVATE ${AVE_WARNING_FLAGS})
  if(AVE_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# ave_library(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# A module library with its public headers under <dir>/include/ave/<module>/.
function(ave_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  ave_target_defaults(${name})
endfunction()

# ave_add_optional_modules(<subdir>...): add each subdirectory that exists. While modules are
# developed in parallel, -DAVE_ONLY_MODULES="framing;pipeline" builds only the listed ones (a
# half-written neighbour then cannot break a configure).
function(ave_add_optional_modules)
  foreach(sub ${ARGN})
    if(AVE_ONLY_MODULES AND NOT sub IN_LIST AVE_ONLY_MODULES)
      continue()
    endif()
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
      add_subdirectory(${sub})
    endif()
  endforeach()
endfunction()
