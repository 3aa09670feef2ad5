# The bundled sample is embedded so `retex demo` works from any directory.
file(GLOB RETEX_SAMPLE_FILES CONFIGURE_DEPENDS ${RETEX_SAMPLE_DIR}/pello_permissive/*)
retex_embed_blobs(RETEX_SAMPLE_BLOBS retex::sample::detail ${RETEX_SAMPLE_DIR} ${RETEX_SAMPLE_FILES})

add_executable(retex
  main.cpp
  cli_common.cpp
  mesh_flags.cpp
  cmd_convert.cpp
  cmd_demo.cpp
  demo_pipelines.cpp
  cmd_devices.cpp
  cmd_info.cpp
  cmd_render.cpp
  cmd_inpaint.cpp
  cmd_synth.cpp
  sample.cpp
  ${RETEX_SAMPLE_BLOBS})
target_include_directories(retex PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(retex PRIVATE retex_imgproc retex_geom retex_synth retex_io CLI11::CLI11)
retex_warnings(retex)
# Method families of `retex synth` built in their own files (see synth_cli.h).
target_sources(retex PRIVATE synth_pixel_cli.cpp)
# retex uv (per-part UV charts).
target_sources(retex PRIVATE cmd_uv.cpp)
# retex retexture (image retexturing, lib/pipelines/retexture).
target_sources(retex PRIVATE cmd_retexture.cpp)
target_sources(retex PRIVATE cmd_retexture_video.cpp demo_video.cpp)
target_link_libraries(retex PRIVATE retex_retexture)
# retex transfer (photo -> shape texture transfer, lib/pipelines/transfer; the mask, view
# estimation and retrieval are lib/vision).
target_sources(retex PRIVATE cmd_transfer.cpp demo_transfer.cpp)
target_link_libraries(retex PRIVATE retex_vision retex_transfer)
# retex insert (object insertion with the estimated illumination, lib/pipelines/transfer/insert).
target_sources(retex PRIVATE cmd_insert.cpp demo_insert.cpp)
# retex flow (dense optical flow, lib/video/flow; .flo / EXR output, lib/io/flo).
target_sources(retex PRIVATE cmd_flow.cpp)
# retex track (points through a video, lib/video/track; video I/O lib/io/video).
target_sources(retex PRIVATE cmd_track.cpp)
target_link_libraries(retex PRIVATE retex_video)
# retex volume (volumetric illustration, lib/pipelines/volume) and its demo part.
target_sources(retex PRIVATE cmd_volume.cpp demo_volume.cpp)
target_link_libraries(retex PRIVATE retex_volume)
# retex volume serve: the browser interface (lib/pipelines/volume/server.h).
target_link_libraries(retex PRIVATE retex_volume_server)
# retex batch (manifests, resumable runs, MPI / Slurm; lib/batch) and its command table.
target_sources(retex PRIVATE cmd_batch.cpp batch_jobs.cpp)
target_link_libraries(retex PRIVATE retex_batch)
# retex colorize (auto-colorization from one image, lib/pipelines/colorize) and its demo part.
target_sources(retex PRIVATE cmd_colorize.cpp demo_colorize.cpp)
target_link_libraries(retex PRIVATE retex_colorize)
