# tests for ave_store
