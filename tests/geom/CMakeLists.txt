retex_add_test(NAME geom_tests
  SOURCES camera_test.cpp views_test.cpp raster_test.cpp mesh_ops_test.cpp
  LIBS retex_geom)
