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
  points_json.cpp
  corrections_json.cpp
  video.cpp)
target_include_directories(retex_io PUBLIC ${PROJECT_SOURCE_DIR}/lib ${OpenCV_INCLUDE_DIRS})
target_link_libraries(retex_io
  PUBLIC retex_core opencv_core opencv_imgproc OpenMeshCore
  PRIVATE OpenEXR::OpenEXR TinyGLTF::TinyGLTF PNG::PNG JPEG::JPEG TIFF::TIFF ${CMAKE_DL_LIBS})
# Only the OpenCV modules io uses: ${OpenCV_LIBS} (every component the project finds) put
# libopencv_videoio -- and through it FFmpeg's ~134 libraries -- into every retex process.
target_compile_definitions(retex_io PUBLIC _USE_MATH_DEFINES)
retex_warnings(retex_io)

# Video files through FFmpeg (libavformat/libavcodec/libswscale/libavutil) in a separate shared
# MODULE that video.cpp dlopen()s on the first video file: linking FFmpeg into retex_io would
# load its ~134 shared libraries into every retex process (docs/video.md "Video I/O").
# Written next to the retex executable; video.cpp also knows this build path.
add_library(retex_video_ffmpeg MODULE video_ffmpeg.cpp)
target_include_directories(retex_video_ffmpeg PRIVATE ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(retex_video_ffmpeg PRIVATE PkgConfig::RETEX_FFMPEG)
set_target_properties(retex_video_ffmpeg PROPERTIES
  PREFIX "" CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/apps/retex)
retex_warnings(retex_video_ffmpeg)
# Only video.cpp gets the path (a target-wide definition would change every io file's flags).
set_source_files_properties(video.cpp PROPERTIES
  COMPILE_DEFINITIONS "RETEX_VIDEO_MODULE_BUILD_PATH=\"$<TARGET_FILE:retex_video_ffmpeg>\"")
# Whatever links retex_io can open videos: build the module with it.
add_dependencies(retex_io retex_video_ffmpeg)
# The volumetric-illustration model file (syntax; lib/pipelines/volume loads what it names).
target_sources(retex_io PRIVATE volume_model.cpp)
