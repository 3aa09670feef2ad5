# lib/pipelines/colorize: stages, the CPD kernel against its twin, and a small end-to-end scene.
retex_add_test(NAME colorize_tests SOURCES stages_test.cpp cpd_test.cpp pipeline_test.cpp gt_test.cpp LIBS retex_colorize)
target_include_directories(colorize_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/geom)
# The mesh segments: parts or the shape-diameter segmentation (issue 23 item 4).
target_sources(colorize_tests PRIVATE segment_test.cpp)
# What the estimated view keeps of the photo (issue 23 item 8a).
target_sources(colorize_tests PRIVATE keep_photo_test.cpp)
