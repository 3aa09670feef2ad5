# lib/pipelines/volume: volumetric illustration after Owada et al. (SIGGRAPH 2004), one file per stage.
add_library(retex_volume
  model.cpp
  section.cpp
  layered.cpp
  oriented.cpp
  examples.cpp
  export.cpp
  ground_truth.cpp)
target_include_directories(retex_volume PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(retex_volume PUBLIC retex_geom retex_synth retex_solve retex_io)
retex_warnings(retex_volume)
target_sources(retex_volume PRIVATE cut_request.cpp)

# `retex volume serve`: the browser interface (server.h). cpp-httplib (Debian libcpp-httplib-dev,
# header-only) and the page under web/, embedded so the binary finds it from any directory.
# Debian builds it as a shared library (libcpp-httplib.so, with OpenSSL / zlib / Brotli support
# compiled in): its pkg-config flags keep the header's class layout that of the library.
find_package(PkgConfig REQUIRED)
pkg_check_modules(RETEX_HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(Threads REQUIRED)
file(GLOB RETEX_VOLUME_WEB_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/*)
retex_embed_blobs(RETEX_VOLUME_WEB_BLOBS retex::volume::web ${CMAKE_CURRENT_SOURCE_DIR}/web ${RETEX_VOLUME_WEB_FILES})
add_library(retex_volume_server server.cpp ${RETEX_VOLUME_WEB_BLOBS})
target_include_directories(retex_volume_server PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(retex_volume_server PUBLIC retex_volume Threads::Threads PRIVATE PkgConfig::RETEX_HTTPLIB)
retex_warnings(retex_volume_server)
