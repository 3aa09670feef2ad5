retex_add_test(NAME transfer_tests
  SOURCES patches_test.cpp register_test.cpp grouping_test.cpp illumination_test.cpp trust_test.cpp pipeline_test.cpp propagate_test.cpp orientation_test.cpp evaluate_test.cpp exemplar_test.cpp stationarity_test.cpp scenes_test.cpp
  LIBS retex_transfer Eigen3::Eigen)
# Object insertion (issue 26): synthetic scenes, a transfer run, the ground truth of tests/data/insert_gt.
retex_add_test(NAME transfer_insert_tests SOURCES insert_test.cpp insert_gt_test.cpp LIBS retex_transfer)
