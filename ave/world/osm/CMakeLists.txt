# ave_world_osm: OSM PBF/XML/Overpass JSON -> building and building:part footprints with tags.
ave_library(ave_world_osm
  SOURCES src/osm_reader.cpp src/overpass_json.cpp src/overpass_fetch.cpp
  PUBLIC_DEPS ave_world_model
  PRIVATE_DEPS ave_dep_osmium nlohmann_json::nlohmann_json CURL::libcurl spdlog::spdlog fmt::fmt)
# GCC 12 at -O3 reports a false -Wstringop-overread inside libosmium's AreaBuilder (osmium's
# own code, inlined into ours, so the include-site pragma cannot reach it).
target_compile_options(ave_world_osm PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overread>)
