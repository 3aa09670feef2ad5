# End-to-end tests of the `retex` binary (run as a subprocess through runCommand).
retex_add_test(NAME cli_tests SOURCES cli_test.cpp render_test.cpp flow_cli_test.cpp track_cli_test.cpp LIBS retex_io)
add_dependencies(cli_tests retex)
# `retex uv` end to end.
retex_add_test(NAME cli_uv_tests SOURCES uv_test.cpp LIBS retex_io)
add_dependencies(cli_uv_tests retex)
# `retex retexture image` end to end (its scenes come from tests/pipelines/retexture).
retex_add_test(NAME cli_retexture_tests SOURCES retexture_test.cpp retexture_video_test.cpp LIBS retex_io)
target_include_directories(cli_retexture_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/pipelines/retexture)
add_dependencies(cli_retexture_tests retex)
# `retex inpaint` end to end.
retex_add_test(NAME cli_inpaint_tests SOURCES inpaint_test.cpp LIBS retex_io)
add_dependencies(cli_inpaint_tests retex)
# `retex synth` (quilt, optimize) end to end.
retex_add_test(NAME cli_synth_tests SOURCES synth_test.cpp LIBS retex_io retex_cl opencv_imgproc)
add_dependencies(cli_synth_tests retex)
# retex synth --method pixel (issue 4).
retex_add_test(NAME cli_pixel_tests SOURCES synth_pixel_test.cpp LIBS retex_io)
add_dependencies(cli_pixel_tests retex)
# `retex transfer` end to end (its scene comes from tests/pipelines/transfer).
retex_add_test(NAME cli_transfer_tests SOURCES transfer_test.cpp LIBS retex_transfer)
target_include_directories(cli_transfer_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/pipelines/transfer)
add_dependencies(cli_transfer_tests retex)
# Hardening (issue 18): inputs kept, interruption, memory checks, lying files, device faults.
retex_add_test(NAME cli_hardening_tests SOURCES hardening_test.cpp LIBS retex_transfer)
target_include_directories(cli_hardening_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/pipelines/transfer)
add_dependencies(cli_hardening_tests retex)
# Conventions (issue 19): one --up, glTF +Y up, crease-angle normals.
retex_add_test(NAME cli_conventions_tests SOURCES conventions_test.cpp LIBS retex_io)
add_dependencies(cli_conventions_tests retex)
# Issue 19: options that do not apply, usage errors, a render that misses the mesh.
retex_add_test(NAME cli_options_tests SOURCES options_test.cpp LIBS retex_io)
add_dependencies(cli_options_tests retex)
# Issue 19: --json keys against docs/cli.md, progress on a terminal, COLMAP models as --camera.
retex_add_test(NAME cli_docs_tests SOURCES docs_test.cpp LIBS retex_transfer)
target_include_directories(cli_docs_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/pipelines/transfer
                           ${PROJECT_SOURCE_DIR}/tests/pipelines/retexture)
add_dependencies(cli_docs_tests retex)
# Issue 21: `retex info` on videos and frame folders, the FFmpeg module missing.
retex_add_test(NAME cli_video_tests SOURCES video_info_test.cpp LIBS retex_io)
add_dependencies(cli_video_tests retex)
# `retex volume` (volumetric illustration) end to end.
retex_add_test(NAME cli_volume_tests SOURCES volume_cli_test.cpp LIBS retex_io)
add_dependencies(cli_volume_tests retex)
# `retex colorize` end to end (its scene comes from tests/pipelines/colorize).
retex_add_test(NAME cli_colorize_tests SOURCES colorize_test.cpp LIBS retex_geom)
target_include_directories(cli_colorize_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/pipelines/colorize ${PROJECT_SOURCE_DIR}/tests/geom)
add_dependencies(cli_colorize_tests retex)
# `retex insert` end to end (object insertion, issue 26; its scene comes from tests/pipelines/transfer).
retex_add_test(NAME cli_insert_tests SOURCES insert_test.cpp LIBS retex_transfer)
target_include_directories(cli_insert_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/pipelines/transfer)
add_dependencies(cli_insert_tests retex)
# `retex colorize --segment sdf` (issue 23 item 4: the shape-diameter segmentation).
retex_add_test(NAME cli_colorize_sdf_tests SOURCES colorize_sdf_test.cpp LIBS retex_geom)
target_include_directories(cli_colorize_sdf_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/pipelines/colorize ${PROJECT_SOURCE_DIR}/tests/geom)
add_dependencies(cli_colorize_sdf_tests retex)
