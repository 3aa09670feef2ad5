# lib/video: optical flow + refinement, point tracking, bilateral trajectory smoothing (issue 21).
add_library(retex_video)
target_link_libraries(retex_video PUBLIC retex_imgproc retex_cl retex_io opencv_video)
retex_warnings(retex_video)
# Dense flow (video/flow.h): OpenCL variational refinement from DIS, forward-backward consistency; twins.
target_sources(retex_video PRIVATE flow.cpp flow_ref.cpp)
# Point tracking (video/track.h): translation + affine reference LK, twins.
target_sources(retex_video PRIVATE track.cpp track_ref.cpp)
# Bilateral trajectory smoothing (video/trajectory.h, Guo et al. §4.1.2): kernel + twin.
target_sources(retex_video PRIVATE trajectory.cpp trajectory_ref.cpp)
