# Tests of lib/pipelines/retexture (Guo et al. image retexturing).
retex_add_test(NAME retexture_tests
  SOURCES ground_truth_test.cpp stages_test.cpp
  LIBS retex_retexture retex_io)
