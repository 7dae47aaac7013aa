# The `ave` program: thin; each subcommand parses its options and calls a module.
add_executable(ave main.cpp)
target_link_libraries(ave PRIVATE ave_core CLI11::CLI11 spdlog::spdlog fmt::fmt)
ave_target_defaults(ave)
