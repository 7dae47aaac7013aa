# GeographicLib is linked directly for Geodesic (a point 1 km away along a geodesic), the
# independent reference of the world-frame tests, and for UTMUPS's convergence and scale, which
# UtmProjection must pass on unchanged; the projection under test is ave_base_geo's.
ave_add_gtest(test_geo
  SOURCES tool_runner.cpp test_utm.cpp test_world_frame.cpp test_geoid.cpp test_magnetic_model.cpp
  LIBS ave_base_geo ave_dep_geographiclib)
