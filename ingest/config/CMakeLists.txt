# ave_ingest_config: aved's one JSON configuration file, parsed and validated into DaemonConfig
# (docs/CONFIG.md). Clock and tracker options are validated by the fusion modules that own them.
ave_library(ave_ingest_config
  SOURCES src/config.cpp
  PUBLIC_DEPS ave_base_core ave_fusion_clock ave_fusion_tracking
  PRIVATE_DEPS nlohmann_json::nlohmann_json fmt::fmt)
