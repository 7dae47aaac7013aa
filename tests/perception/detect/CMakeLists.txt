# tests for ave_perception_detect: decoders on hand-made tensors, the shared models against their READMEs'
# reference tables, HOG, errors for bad models, and the appearance descriptor on PETS 2009.
ave_add_gtest(test_detect
  SOURCES detect_decode_test.cpp detect_models_test.cpp detect_appearance_test.cpp detect_cli_test.cpp
  LIBS ave_perception_detect ave_dep_opencv_dnn nlohmann_json::nlohmann_json fmt::fmt)

# `ave detect` is run as the real program.
add_dependencies(test_detect ave)
target_compile_definitions(test_detect PRIVATE AVE_DETECT_CLI="$<TARGET_FILE:ave>")
