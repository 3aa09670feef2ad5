retex_add_test(NAME geom_tests
  SOURCES camera_test.cpp views_test.cpp raster_test.cpp mesh_ops_test.cpp up_test.cpp
  LIBS retex_geom)
# Per-part UV charts (lib/geom/uv_charts).
retex_add_test(NAME geom_uv_tests SOURCES uv_test.cpp LIBS retex_geom)
# Shading basis and textured rendering / export round trips (lib/geom/shading, textured).
retex_add_test(NAME geom_shade_tests SOURCES shading_test.cpp textured_test.cpp LIBS retex_geom TinyGLTF::TinyGLTF)
# COLMAP text models as cameras (lib/geom/colmap).
retex_add_test(NAME geom_colmap_tests SOURCES colmap_test.cpp LIBS retex_geom opencv_calib3d)
# Ray casting (lib/geom/raycast) and the shape diameter function with its segmentation
# (lib/geom/sdf, sdf_segment) against CGAL 5.5's Surface_mesh_segmentation (the reference).
find_package(CGAL QUIET CONFIG)
retex_add_test(NAME geom_sdf_tests SOURCES raycast_test.cpp sdf_test.cpp sdf_cgal.cpp LIBS retex_geom CGAL::CGAL)
