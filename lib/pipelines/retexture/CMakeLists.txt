# lib/pipelines/retexture: image retexturing after Guo et al. (TVCG 2008) §3, one file per stage.
find_package(CGAL QUIET CONFIG)
retex_require(CGAL_FOUND "CGAL 5 (2D constrained Delaunay triangulation)" "libcgal-dev")
add_library(retex_retexture
  roi.cpp
  mesh.cpp
  normals.cpp
  parameterize.cpp
  plane.cpp
  poisson.cpp
  lighting.cpp
  uv_field.cpp
  retexture.cpp
  video.cpp)
target_include_directories(retex_retexture PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(retex_retexture PUBLIC retex_imgproc retex_io Eigen3::Eigen PRIVATE CGAL::CGAL)
# The video driver (video.cpp, Guo et al. §4) tracks the mesh with lib/video.
target_link_libraries(retex_retexture PUBLIC retex_video PRIVATE opencv_features2d opencv_calib3d)
option(RETEX_RETEXTURE_MULTIGRID "Poisson refinement on lib/solve's OpenCL multigrid (else Eigen direct)" ON)
if(RETEX_RETEXTURE_MULTIGRID AND TARGET retex_solve)
  target_link_libraries(retex_retexture PUBLIC retex_solve)
  target_compile_definitions(retex_retexture PRIVATE RETEX_HAVE_SOLVE=1)
  set(RETEX_RETEXTURE_HAS_SOLVE ON CACHE INTERNAL "retex_retexture uses lib/solve")
else()
  set(RETEX_RETEXTURE_HAS_SOLVE OFF CACHE INTERNAL "retex_retexture uses lib/solve")
endif()
retex_warnings(retex_retexture)
# Video retexturing §4.1: local and global trajectory optimization (video_optimize.h, issue 22 items 4-5).
target_sources(retex_retexture PRIVATE video_optimize.cpp)
# Video retexturing ground truth and figures (video_eval.h, issue 22 item 8): synthetic sequences,
# drift / warping error, chained DIS / PyrLK / video::trackPoints baselines.
target_sources(retex_retexture PRIVATE video_eval.cpp)
target_link_libraries(retex_retexture PUBLIC retex_video)
# Video retexturing §4.2: visibility shifting (video_visibility.h, issue 22 item 6).
target_sources(retex_retexture PRIVATE video_visibility.cpp)
