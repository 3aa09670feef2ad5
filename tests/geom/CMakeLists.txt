retex_add_test(NAME geom_tests
  SOURCES camera_test.cpp views_test.cpp raster_test.cpp mesh_ops_test.cpp
  LIBS retex_geom)
# Per-part UV charts (lib/geom/uv_charts).
retex_add_test(NAME geom_uv_tests SOURCES uv_test.cpp LIBS retex_geom)
