# Benchmarks (Google Benchmark). Build the release preset and run from the project root:
#   build/release/bench/bench_world_build
add_executable(bench_world_build world_build_bench.cpp)
target_link_libraries(bench_world_build PRIVATE ave_world_build ave_world_files ave_dep_osmium benchmark::benchmark)
target_compile_definitions(bench_world_build PRIVATE AVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
ave_target_defaults(bench_world_build)

add_subdirectory(exif)
add_subdirectory(fusion)
add_subdirectory(render)
add_subdirectory(ingest)
add_subdirectory(detect)
add_subdirectory(tracking)
add_subdirectory(world)
