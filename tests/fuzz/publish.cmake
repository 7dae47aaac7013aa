# The publish socket's protocol (ingest/publish, docs/PUBLISH.md): what subscribers and the daemon
# send each other.
ave_add_fuzzer(publish_fuzz SOURCES ${CMAKE_CURRENT_LIST_DIR}/publish_fuzz.cpp LIBS ave_ingest_publish)
