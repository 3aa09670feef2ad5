# lib/geom: cameras and views, the OpenCL rasterizer (kernels/geom/) and its C++ twins.
add_library(retex_geom
  camera.cpp
  views.cpp
  mesh_ops.cpp up_axis.cpp
  raster.cpp raster_ref.cpp)
target_link_libraries(retex_geom PUBLIC retex_cl retex_io)
retex_warnings(retex_geom)
# Shading basis and textured rendering (kernels/geom/shade.cl, textured.cl) with their twins.
target_sources(retex_geom PRIVATE shading.cpp shading_ref.cpp textured.cpp textured_ref.cpp)
# A textured shape's export (OBJ+MTL+PNG, glTF) and the cameras of its preview renders.
target_sources(retex_geom PRIVATE textured_shape.cpp)
# Per-part UV charts (host code, Eigen sparse solvers).
target_sources(retex_geom PRIVATE uv_charts.cpp)
target_link_libraries(retex_geom PRIVATE Eigen3::Eigen)
target_sources(retex_geom PRIVATE colmap.cpp)  # COLMAP text models as cameras
# Swept-stroke cuts: cut parameterization, region labels, the model split (CGAL PMP clip).
find_package(CGAL QUIET CONFIG)
target_sources(retex_geom PRIVATE cut.cpp)
target_link_libraries(retex_geom PRIVATE CGAL::CGAL)
# Ray casting (BVH on the host, kernels/geom/raycast.cl; twin raycast_ref.cpp) and the shape
# diameter function with its segmentation (GMM + alpha-expansion on cv::detail::GCGraph).
target_sources(retex_geom PRIVATE raycast.cpp raycast_ref.cpp sdf.cpp sdf_segment.cpp)
set_source_files_properties(raycast_ref.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
