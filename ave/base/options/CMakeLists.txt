# ave_base_options: the one options idiom. An options struct lists its members once (visit); that
# list drives "key=value" text, JSON, --print-config and the option tables of docs/.
ave_library(ave_base_options
  SOURCES src/options.cpp src/options_json.cpp
  PUBLIC_DEPS nlohmann_json::nlohmann_json
  PRIVATE_DEPS ave_base_core fmt::fmt)
