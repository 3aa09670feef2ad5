# lib/io: images (libpng, libjpeg, libtiff, OpenEXR), meshes (OpenMesh data model, own OBJ/PLY/OFF
# readers and writers), textured-mesh export (OBJ+MTL+PNG, glTF binary).
add_library(retex_io
  image.cpp
  codecs.cpp
  exr.cpp
  mesh.cpp
  mesh_build.cpp
  mesh_io.cpp
  obj_reader.cpp
  obj_writer.cpp
  ply.cpp
  off.cpp
  obj_export.cpp
  mtl.cpp
  gltf_export.cpp
  flo.cpp
  points_json.cpp)
target_include_directories(retex_io PUBLIC ${PROJECT_SOURCE_DIR}/lib ${OpenCV_INCLUDE_DIRS})
target_link_libraries(retex_io
  PUBLIC retex_core ${OpenCV_LIBS} OpenMeshCore
  PRIVATE OpenEXR::OpenEXR TinyGLTF::TinyGLTF PNG::PNG JPEG::JPEG TIFF::TIFF)
target_compile_definitions(retex_io PUBLIC _USE_MATH_DEFINES)
retex_warnings(retex_io)
