ave_library(ave_world_mesh
  SOURCES src/polygon_ops.cpp src/mesh_checks.cpp src/building_mesh.cpp
  PUBLIC_DEPS ave_world_model GEOS::geos_c Eigen3::Eigen)
# Only GEOS's reentrant API may be used here: no global GEOS state.
target_compile_definitions(ave_world_mesh PRIVATE GEOS_USE_ONLY_R_API)
