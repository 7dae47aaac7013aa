# The daemon's throughput: N simulated phones through the real pipeline (TCP, queues, fusion,
# store, recording), and replay speed. A bench command, not Google Benchmark: each run lasts
# seconds of real time, since a sustained rate is the question.
#   build/release/bench/ingest/bench_ingest [--seconds S] [--max-phones N] [--replay-seconds S]
if(TARGET ave_ingest_pipeline)
  add_executable(bench_ingest ingest_bench.cpp)
  target_link_libraries(bench_ingest PRIVATE ave_ingest_pipeline ave_devices_framing ave_ingest_synthetic ave_ingest_store ave_base_geo
                        CLI11::CLI11 fmt::fmt spdlog::spdlog Threads::Threads)
  ave_target_defaults(bench_ingest)
  # The hostile-input soak of a real aved (docs/SECURITY.md):
  #   build/release/bench/ingest/aved_soak --aved build/release/ingest/pipeline/aved [--minutes 10] [--phones 8]
  add_executable(aved_soak soak.cpp)
  target_link_libraries(aved_soak PRIVATE ave_devices_framing ave_ingest_recording ave_ingest_store ave_ingest_synthetic ave_base_core
                        CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
  ave_target_defaults(aved_soak)
endif()
