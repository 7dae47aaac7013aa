# tests for ave_geo
