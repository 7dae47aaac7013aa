# MCAP replay logs (ingest/recording): the reader's indexed and linear paths, scan(), recover()
# and the JSON payload decoder on arbitrary bytes.
ave_add_fuzzer(mcap_fuzz SOURCES ${CMAKE_CURRENT_LIST_DIR}/mcap_fuzz.cpp LIBS ave_ingest_recording)
