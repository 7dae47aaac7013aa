ave_add_gtest(test_cli SOURCES cli_test.cpp LIBS nlohmann_json::nlohmann_json fmt::fmt)
target_compile_definitions(test_cli PRIVATE AVE_CLI_PATH="$<TARGET_FILE:ave>")
add_dependencies(test_cli ave)

ave_add_gtest(test_track_cli SOURCES track_cli_test.cpp LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(test_track_cli PRIVATE AVE_CLI_PATH="$<TARGET_FILE:ave>")
add_dependencies(test_track_cli ave)
