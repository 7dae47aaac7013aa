# aved's configuration file (ingest/config, docs/CONFIG.md), and through it the options idiom's
# JSON reader (ave/base/options).
ave_add_fuzzer(config_fuzz SOURCES ${CMAKE_CURRENT_LIST_DIR}/config_fuzz.cpp LIBS ave_ingest_config ave_base_options)
