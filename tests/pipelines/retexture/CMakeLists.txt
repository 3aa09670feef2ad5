# Tests of lib/pipelines/retexture (Guo et al. image retexturing).
retex_add_test(NAME retexture_tests
  SOURCES ground_truth_test.cpp stages_test.cpp plane_test.cpp video_test.cpp
  LIBS retex_retexture retex_io)
if(RETEX_RETEXTURE_HAS_SOLVE)
  target_compile_definitions(retexture_tests PRIVATE RETEX_HAVE_SOLVE=1)  # multigrid vs Eigen checks
endif()
# Video §4.1 local and global optimization (issue 22 items 4-5).
target_sources(retexture_tests PRIVATE video_optimize_test.cpp)
target_link_libraries(retexture_tests PRIVATE retex_video)
# Video retexturing ground truth and metrics (issue 22 item 8).
target_sources(retexture_tests PRIVATE video_eval_test.cpp)
target_link_libraries(retexture_tests PRIVATE opencv_imgcodecs)
# Video visibility shifting (issue 22 item 6).
target_sources(retexture_tests PRIVATE video_visibility_test.cpp)
