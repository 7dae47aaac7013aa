# Frame time of the scene renderer at 1920x1080 with 0, 1, 8 and 32 live projectors (depth maps
# cached, glFinish per frame), as ratios to the 0-projector frame of the same run, and the time
# from a new projector's arrival to its first displayed frame (overlapping and spread projectors,
# and with RendererOptions::max_projectors_per_fragment = 4). Run from the project root:
#   build/release/bench/render/bench_render --benchmark_counters_tabular=true
add_executable(bench_render render_bench.cpp)
target_link_libraries(bench_render PRIVATE ave_app_render ave_world_synth ave_world_build ave_base_core PkgConfig::EPOXY
                      benchmark::benchmark)
ave_target_defaults(bench_render)
