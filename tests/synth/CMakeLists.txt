retex_add_test(NAME synth_tests
  SOURCES patchmatch_test.cpp metrics_test.cpp quilt_test.cpp
  LIBS retex_synth retex_io)
# Texture optimization, voting and completion (issue 3 items 2 and 4).
retex_add_test(NAME em_tests
  SOURCES vote_test.cpp optimize_test.cpp inpaint_test.cpp
  LIBS retex_synth retex_io)
retex_add_test(NAME pixel_tests SOURCES pixel_test.cpp LIBS retex_synth retex_io)
retex_add_test(NAME pixel_mask_tests SOURCES pixel_mask_test.cpp LIBS retex_synth retex_io)
# Completion that continues the pattern, repeating-pattern detection (issue 20).
retex_add_test(NAME inpaint_pattern_tests SOURCES period_test.cpp inpaint_demo_test.cpp LIBS retex_synth retex_io)
retex_add_test(NAME relabel_tests SOURCES maxflow_test.cpp LIBS retex_synth)  # the inpaint relabelling max-flow (issue 20 item 5)
