# Tests of lib/pipelines/volume (Owada et al. volumetric illustration) and the cuts of lib/geom/cut.
retex_add_test(NAME volume_tests
  SOURCES volume_test.cpp cut_test.cpp ground_truth_test.cpp
  LIBS retex_volume retex_io)
