# tests for ave_world_shape
