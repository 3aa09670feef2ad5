# lib/pipelines/colorize: auto-colorization of a 3D model from one image (Liu et al. 2017),
# one file per stage; the view estimation and object mask are lib/vision's, renders and UV
# charts lib/geom's, synthesis and completion lib/synth's, seam levelling lib/solve's.
add_library(retex_colorize
  flatten.cpp
  quadtree.cpp
  isomap.cpp
  regions.cpp
  cpd.cpp
  cpd_ref.cpp
  correspondence.cpp
  views.cpp
  project.cpp
  seams.cpp
  segment.cpp
  pipeline.cpp
  evaluate.cpp)
target_link_libraries(retex_colorize PUBLIC retex_vision retex_geom retex_synth retex_solve retex_io opencv_imgproc
  PRIVATE Eigen3::Eigen)
retex_warnings(retex_colorize)
