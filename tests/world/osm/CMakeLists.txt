# tests for ave_world_osm
