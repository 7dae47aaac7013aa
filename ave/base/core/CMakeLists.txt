ave_library(ave_base_core
  SOURCES src/error.cpp src/shared_data.cpp src/atomic_file.cpp src/token_file.cpp src/temp_dir.cpp src/edit_distance.cpp src/image_header.cpp src/regular_file.cpp src/terminal_text.cpp src/ip_address.cpp
  PUBLIC_DEPS fmt::fmt Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS ZLIB::ZLIB)
