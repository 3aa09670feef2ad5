retex_add_test(NAME synth_tests
  SOURCES patchmatch_test.cpp metrics_test.cpp quilt_test.cpp
  LIBS retex_synth retex_io)
retex_add_test(NAME pixel_tests SOURCES pixel_test.cpp LIBS retex_synth retex_io)
