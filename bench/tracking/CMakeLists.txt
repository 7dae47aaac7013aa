# PETS 2009 S2.L1 scored with the MOTChallenge rules beside the published figures (not a Google
# Benchmark: its output is a table of scores, not timings).
add_executable(bench_pets09 pets09_bench.cpp)
target_link_libraries(bench_pets09 PRIVATE ave_fusion_camera_tracking ave_fusion_mot ave_base_core nlohmann_json::nlohmann_json spdlog::spdlog)
ave_target_defaults(bench_pets09)

# A simulated crowd in Monaco seen by fixed cameras and a phone (fusion/crowd_sim), scored in world
# coordinates: placement error per camera kind, MOTA / MOTP / IDF1 at 1 m.
add_executable(bench_monaco_tracking monaco_bench.cpp)
target_link_libraries(bench_monaco_tracking PRIVATE ave_fusion_crowd_sim ave_world_build ave_base_core)
ave_target_defaults(bench_monaco_tracking)
