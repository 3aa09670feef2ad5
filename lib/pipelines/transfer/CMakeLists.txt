# lib/pipelines/transfer: texture transfer from a photo to a segmented shape
# (Wang et al. 2016), one file per stage. Host-side stages on OpenCV / Eigen; renders go
# through the geom rasterizer; the object mask and the view estimation are lib/vision's.
add_library(retex_transfer
  patches.cpp
  register.cpp
  grouping.cpp
  illumination.cpp
  trust.cpp
  base_texture.cpp
  exemplar.cpp
  stationarity.cpp
  orientation.cpp
  output.cpp
  pipeline.cpp
  propagate.cpp)
target_link_libraries(retex_transfer PUBLIC retex_vision retex_geom retex_synth retex_io opencv_imgproc opencv_features2d opencv_flann opencv_video
  PRIVATE Eigen3::Eigen)
# Object insertion with the estimated illumination (Wang et al. 2016 §7.1).
target_sources(retex_transfer PRIVATE insert.cpp)
retex_warnings(retex_transfer)
