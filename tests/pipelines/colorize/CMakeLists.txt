# lib/pipelines/colorize: stages, the CPD kernel against its twin, and a small end-to-end scene.
retex_add_test(NAME colorize_tests SOURCES stages_test.cpp cpd_test.cpp pipeline_test.cpp gt_test.cpp LIBS retex_colorize)
target_include_directories(colorize_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/geom)
