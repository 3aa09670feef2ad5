# Tests of lib/pipelines/retexture (Guo et al. image retexturing).
retex_add_test(NAME retexture_tests
  SOURCES ground_truth_test.cpp stages_test.cpp plane_test.cpp video_test.cpp
  LIBS retex_retexture retex_io)
if(RETEX_RETEXTURE_HAS_SOLVE)
  target_compile_definitions(retexture_tests PRIVATE RETEX_HAVE_SOLVE=1)  # multigrid vs Eigen checks
endif()
