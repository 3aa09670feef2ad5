# lib/geom: cameras and views, the OpenCL rasterizer (kernels/geom/) and its C++ twins.
add_library(retex_geom
  camera.cpp
  views.cpp
  mesh_ops.cpp
  raster.cpp raster_ref.cpp)
target_link_libraries(retex_geom PUBLIC retex_cl retex_io)
retex_warnings(retex_geom)
# Per-part UV charts (host code, Eigen sparse solvers).
target_sources(retex_geom PRIVATE uv_charts.cpp)
target_link_libraries(retex_geom PRIVATE Eigen3::Eigen)
