add_library(retex_imgproc
  color.cpp color_ref.cpp
  pyramid.cpp pyramid_ref.cpp
  resample.cpp resample_ref.cpp)
target_link_libraries(retex_imgproc PUBLIC retex_cl opencv_imgproc)
retex_warnings(retex_imgproc)
