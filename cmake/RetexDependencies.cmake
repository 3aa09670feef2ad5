# Finds every dependency and, when one is missing, stops with the Debian 12
# package that provides it.
include_guard(GLOBAL)

macro(retex_require found what package)
  if(NOT ${found})
    # Indented lines are printed as they are (CMake word-wraps the rest).
    message(FATAL_ERROR
      "retex: ${what} not found. Install it with:\n"
      "    apt-get install ${package}\n"
      "or run ./setup.sh, which installs every dependency.")
  endif()
endmacro()

find_package(OpenCL QUIET)
retex_require(OpenCL_FOUND "OpenCL ICD loader and headers" "ocl-icd-opencl-dev opencl-headers")
find_path(RETEX_CLHPP_INCLUDE CL/opencl.hpp)
retex_require(RETEX_CLHPP_INCLUDE "OpenCL C++ bindings (CL/opencl.hpp)" "opencl-clhpp-headers")

find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs features2d calib3d video videoio photo)
retex_require(OpenCV_FOUND "OpenCV 4" "libopencv-dev")
# PNG / JPEG / TIFF files are read and written with these directly (lib/io/codecs.cpp):
# OpenCV's imgcodecs loads GDAL and ~140 other shared libraries, ~0.1 s per process.
find_package(PNG QUIET)
retex_require(PNG_FOUND "libpng" "libpng-dev")
find_package(JPEG QUIET)
retex_require(JPEG_FOUND "libjpeg" "libjpeg62-turbo-dev")
find_package(TIFF QUIET)
retex_require(TIFF_FOUND "libtiff" "libtiff-dev")
# FFmpeg (video files, lib/io/video_ffmpeg.cpp): linked only into the dlopen()ed module
# retex_video_ffmpeg, never into retex (libavformat alone pulls ~134 shared libraries).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(RETEX_FFMPEG QUIET IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
endif()
retex_require(RETEX_FFMPEG_FOUND "FFmpeg libraries (libavformat libavcodec libswscale libavutil)"
              "libavformat-dev libavcodec-dev libswscale-dev libavutil-dev pkg-config")
find_package(Eigen3 QUIET NO_MODULE)
retex_require(Eigen3_FOUND "Eigen 3" "libeigen3-dev")
find_package(OpenMesh QUIET)
retex_require(OpenMesh_FOUND "OpenMesh" "libopenmesh-dev")
find_package(OpenEXR QUIET CONFIG)
retex_require(OpenEXR_FOUND "OpenEXR 3" "libopenexr-dev")
find_package(TinyGLTF QUIET CONFIG)
retex_require(TinyGLTF_FOUND "TinyGLTF" "libtinygltf-dev")
find_package(nlohmann_json QUIET CONFIG)
retex_require(nlohmann_json_FOUND "nlohmann-json" "nlohmann-json3-dev")
find_package(spdlog QUIET CONFIG)
retex_require(spdlog_FOUND "spdlog" "libspdlog-dev")
find_package(CLI11 QUIET CONFIG)
retex_require(CLI11_FOUND "CLI11" "libcli11-dev")
find_package(Threads REQUIRED)

if(NOT TARGET OpenMeshCore)
  message(FATAL_ERROR "retex: OpenMesh config found but target OpenMeshCore missing; reinstall libopenmesh-dev")
endif()
