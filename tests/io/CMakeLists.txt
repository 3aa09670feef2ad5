retex_add_test(NAME io_tests
  SOURCES
    image_test.cpp
    exr_test.cpp
    mesh_test.cpp
    obj_test.cpp
    ply_off_test.cpp
    export_test.cpp
    robustness_test.cpp
  LIBS retex_io OpenEXR::OpenEXR TinyGLTF::TinyGLTF PNG::PNG JPEG::JPEG TIFF::TIFF)
