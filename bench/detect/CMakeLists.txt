# bench_detect: ave::detect::Detector per shared model (whole detect() and the bare forward pass
# in the same run) and the HOG people detector (see bench_detect.cpp).
add_executable(bench_detect bench_detect.cpp)
target_link_libraries(bench_detect PRIVATE ave_perception_detect ave_dep_opencv_dnn benchmark::benchmark fmt::fmt)
target_compile_definitions(bench_detect PRIVATE AVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
ave_target_defaults(bench_detect)
