ave_add_gtest(test_world_mesh
  SOURCES test_polygon_ops.cpp test_mesh_checks.cpp test_building_mesh.cpp
  LIBS ave_world_mesh)
