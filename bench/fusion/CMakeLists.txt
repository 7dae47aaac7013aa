# Orientation filter throughput (9D updates per second per core) with a Madgwick baseline:
#   build/release/bench/fusion/bench_fusion_orientation
add_executable(bench_fusion_orientation orientation_bench.cpp)
target_link_libraries(bench_fusion_orientation PRIVATE ave_fusion_orientation benchmark::benchmark)
ave_target_defaults(bench_fusion_orientation)
