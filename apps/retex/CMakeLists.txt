# The bundled sample is embedded so `retex demo` works from any directory.
file(GLOB RETEX_SAMPLE_FILES CONFIGURE_DEPENDS ${RETEX_SAMPLE_DIR}/pello_permissive/*)
retex_embed_blobs(RETEX_SAMPLE_BLOBS retex::sample::detail ${RETEX_SAMPLE_DIR} ${RETEX_SAMPLE_FILES})

add_executable(retex
  main.cpp
  cli_common.cpp
  cmd_convert.cpp
  cmd_demo.cpp
  cmd_devices.cpp
  cmd_info.cpp
  cmd_render.cpp
  sample.cpp
  ${RETEX_SAMPLE_BLOBS})
target_include_directories(retex PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(retex PRIVATE retex_imgproc retex_geom retex_io CLI11::CLI11)
retex_warnings(retex)
# retex uv (per-part UV charts).
target_sources(retex PRIVATE cmd_uv.cpp)
