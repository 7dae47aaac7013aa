# ave_world_osm: OSM PBF/XML/Overpass JSON -> building and building:part footprints with tags.
ave_library(ave_world_osm
  SOURCES src/osm_reader.cpp src/overpass_json.cpp src/overpass_fetch.cpp
  PUBLIC_DEPS ave_world_model
  PRIVATE_DEPS ave_dep_osmium nlohmann_json::nlohmann_json CURL::libcurl spdlog::spdlog fmt::fmt)
