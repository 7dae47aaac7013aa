# WorldRaycaster cast() and occluded() time per ray on the synthetic town:
#   build/release/bench/world/bench_world_raycast
add_executable(bench_world_raycast raycast_bench.cpp)
target_link_libraries(bench_world_raycast PRIVATE ave_world_raycast ave_world_build ave_world_synth ave_base_core
                      benchmark::benchmark)
ave_target_defaults(bench_world_raycast)
