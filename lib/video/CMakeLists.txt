# lib/video: optical flow + refinement, point tracking, bilateral trajectory smoothing (issue 21).
add_library(retex_video
  trajectory.cpp trajectory_ref.cpp)
target_link_libraries(retex_video PUBLIC retex_imgproc retex_cl retex_io opencv_video)
retex_warnings(retex_video)
