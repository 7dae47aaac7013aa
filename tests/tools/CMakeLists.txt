# The layering check (tools/check_layers.py): its own test on a fixture project that breaks it on
# purpose, and the check on this build tree, which must pass.
add_test(NAME Tools.CheckLayersCatchesUpwardEdgesAndPeeks
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_layers_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/check_layers_fixture)
# A configure of its own (the file-API query must exist before CMake configures), with the
# benchmarks in, so that every library and program of the project is checked.
add_test(NAME Tools.LayersRunDownward
         COMMAND python3 ${PROJECT_SOURCE_DIR}/tools/check_layers.py ${CMAKE_CURRENT_BINARY_DIR}/layers_tree
                 --configure ${PROJECT_SOURCE_DIR} -DAVE_BUILD_BENCH=ON -DAVE_BUILD_FUZZERS=OFF)
set_tests_properties(Tools.CheckLayersCatchesUpwardEdgesAndPeeks Tools.LayersRunDownward PROPERTIES LABELS unit)
