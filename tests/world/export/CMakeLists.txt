# tests for ave_world_export
