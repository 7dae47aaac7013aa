# bench_exif: ave_perception_photo vs exiftool on the shared photo corpus (see exif_bench.cpp).
add_executable(bench_exif exif_bench.cpp)
target_link_libraries(bench_exif PRIVATE ave_perception_photo benchmark::benchmark)
target_compile_definitions(bench_exif PRIVATE AVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
ave_target_defaults(bench_exif)
