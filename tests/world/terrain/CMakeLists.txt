# tests for ave_world_terrain
