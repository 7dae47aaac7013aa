# ave_fusion_mot: MOTChallenge text files and the CLEAR MOT / identity metrics (devkit protocol), image
# boxes or ground-plane positions.
ave_library(ave_fusion_mot
  SOURCES src/mot_file.cpp src/mot_metrics.cpp
  PUBLIC_DEPS ave_base_core nlohmann_json::nlohmann_json
  PRIVATE_DEPS ave_fusion_assignment fmt::fmt Eigen3::Eigen)
