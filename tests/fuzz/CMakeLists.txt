# libFuzzer targets, one per loader (RETEX_FUZZ=ON, clang only; see docs/testing.md).
# The top-level CMakeLists compiles every retex library with
# -fsanitize=fuzzer-no-link,address,undefined when RETEX_FUZZ is on; these executables add
# libFuzzer's main. Each runs one entry of fuzz_entries.h.
set(RETEX_FUZZ_TARGETS fuzz_image fuzz_exr fuzz_obj fuzz_ply fuzz_off fuzz_camera_json fuzz_mtl fuzz_colmap fuzz_flo
  fuzz_video)
# Point sets and tracks (lib/io/points_json).
list(APPEND RETEX_FUZZ_TARGETS fuzz_points_json fuzz_tracks_json)
# Trajectory corrections (lib/io/corrections_json, retexture video --corrections).
list(APPEND RETEX_FUZZ_TARGETS fuzz_corrections_json)
# Volumetric-illustration model files (lib/io/volume_model).
list(APPEND RETEX_FUZZ_TARGETS fuzz_volume_model)
# The batch manifest reader (lib/batch/manifest).
list(APPEND RETEX_FUZZ_TARGETS fuzz_batch_manifest)
# retex insert's JSON: the illumination.json basis record, --lights files (lib/pipelines/transfer).
list(APPEND RETEX_FUZZ_TARGETS fuzz_insert_json)
# A saved video track's JSON (lib/pipelines/retexture/video.h, parseVideoTrack).
list(APPEND RETEX_FUZZ_TARGETS fuzz_video_track_json)
foreach(target ${RETEX_FUZZ_TARGETS})
  add_executable(${target} fuzz_main.cpp)
  target_compile_definitions(${target} PRIVATE RETEX_FUZZ_ENTRY="${target}")
  target_link_libraries(${target} PRIVATE retex_io retex_geom)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  retex_warnings(${target})
endforeach()
foreach(target ${RETEX_FUZZ_TARGETS})
  target_link_libraries(${target} PRIVATE retex_batch)  # fuzz_entries.h holds the batch manifest entry
# Every entry is in one table (fuzz_entries.h), so every target links the insertion's parsers.
  target_link_libraries(${target} PRIVATE retex_transfer)
  target_link_libraries(${target} PRIVATE retex_retexture)  # the saved video track's parser
endforeach()
add_custom_target(fuzz_targets DEPENDS ${RETEX_FUZZ_TARGETS})

# Regenerates the image, EXR and video seeds: fuzz_make_seeds tests/fuzz/corpus (see make_seeds.cpp).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE retex_io OpenEXR::OpenEXR PNG::PNG JPEG::JPEG TIFF::TIFF)
retex_warnings(fuzz_make_seeds)
