# tests for ave_world_mesh
