# lib/video: dense optical flow (flow*), point tracking (track*), trajectory smoothing (trajectory*).
add_library(retex_video
  flow.cpp flow_ref.cpp)
target_link_libraries(retex_video PUBLIC retex_imgproc retex_cl retex_io opencv_video)
retex_warnings(retex_video)
