retex_add_test(NAME io_tests
  SOURCES
    image_test.cpp
    exr_test.cpp
    mesh_test.cpp
    obj_test.cpp
    ply_off_test.cpp
    export_test.cpp
    mtl_test.cpp
    robustness_test.cpp
    flo_test.cpp
    points_json_test.cpp
    corrections_json_test.cpp
    video_test.cpp
  LIBS retex_io OpenEXR::OpenEXR TinyGLTF::TinyGLTF PNG::PNG JPEG::JPEG TIFF::TIFF opencv_imgcodecs)

# tests/fuzz's corpus and regression inputs through the fuzz targets' entries (its own
# executable: the camera entry needs retex_geom, a layer above io).
retex_add_test(NAME fuzz_replay_tests
  SOURCES fuzz_replay_test.cpp
  LIBS retex_io retex_geom)
target_link_libraries(fuzz_replay_tests PRIVATE retex_batch)  # the batch manifest entry
# The fuzz entry of retex insert's JSON (illumination.json basis record, --lights files).
target_link_libraries(fuzz_replay_tests PRIVATE retex_transfer)
# The fuzz entry of a saved video track's JSON (retexture video --keep-intermediates).
target_link_libraries(fuzz_replay_tests PRIVATE retex_retexture)
