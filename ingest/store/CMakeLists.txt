# ave_store: the SQLite store
