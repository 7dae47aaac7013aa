# ave_ingest_service: aved's systemd integration (sd_notify READY/STATUS/STOPPING, watchdog pings).
ave_library(ave_ingest_service
  SOURCES src/service_notifier.cpp
  PUBLIC_DEPS ave_base_core
  PRIVATE_DEPS PkgConfig::SYSTEMD spdlog::spdlog)
