add_executable(retex-bench bench_main.cpp imgproc_bench.cpp geom_bench.cpp synth_bench.cpp solve_bench.cpp)
target_include_directories(retex-bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(retex-bench PRIVATE retex_imgproc retex_geom retex_synth retex_solve retex_io CLI11::CLI11 opencv_imgproc opencv_photo)
retex_warnings(retex-bench)
target_compile_definitions(retex-bench PRIVATE RETEX_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# UV charting (lib/geom/uv_charts, host code).
target_sources(retex-bench PRIVATE uv_bench.cpp)
# Texture optimization and completion (bench/em_bench.cpp); shift-map from opencv_xphoto (libopencv-contrib-dev).
target_sources(retex-bench PRIVATE em_bench.cpp)
target_link_libraries(retex-bench PRIVATE opencv_xphoto)
# Image retexturing (lib/pipelines/retexture): whole pipeline and UV-field application.
target_sources(retex-bench PRIVATE retexture_bench.cpp)
target_link_libraries(retex-bench PRIVATE retex_retexture)
# Photo -> shape transfer (lib/pipelines/transfer): pruned patch registration; view estimation (lib/vision).
target_sources(retex-bench PRIVATE transfer_bench.cpp)
target_link_libraries(retex-bench PRIVATE retex_vision retex_transfer)
# Pixel-based synthesis (lib/synth/pixel): issue 4 sizes and real-texture BDS.
target_sources(retex-bench PRIVATE pixel_bench.cpp)
# Dense optical flow (lib/video/flow): EPE and time against OpenCV's DIS, Farneback, VariationalRefinement.
target_sources(retex-bench PRIVATE video_flow_bench.cpp)
# Point tracking (lib/video/track): drift and time per frame vs chained PyrLK / DIS.
target_sources(retex-bench PRIVATE video_track_bench.cpp)
# Bilateral trajectory smoothing (lib/video/trajectory, issue 21 item 5).
target_sources(retex-bench PRIVATE video_trajectory_bench.cpp)
target_link_libraries(retex-bench PRIVATE retex_video opencv_imgcodecs)
# PatchMatch time-to-quality against a sequential Barnes et al. 2009 PatchMatch (issue 20 item 6):
# the baseline compiled -O2 with OpenMP over 2 bands, as the issue specifies.
find_package(OpenMP REQUIRED COMPONENTS CXX)
target_sources(retex-bench PRIVATE patchmatch_barnes_bench.cpp)
set_source_files_properties(patchmatch_barnes_bench.cpp PROPERTIES COMPILE_OPTIONS "-O2")
target_link_libraries(retex-bench PRIVATE OpenMP::OpenMP_CXX)
# Video retexturing §4.1 (lib/pipelines/retexture/video_optimize): local and global trajectory optimization.
target_sources(retex-bench PRIVATE retexture_video_optimize_bench.cpp)
# Video retexturing ground truth (lib/pipelines/retexture/video_eval, issue 22 item 8): drift and
# warping error of chained DIS / PyrLK / video::trackPoints on synthetic clips.
target_sources(retex-bench PRIVATE retexture_video_bench.cpp)
# Volumetric illustration (lib/pipelines/volume): cut time and the POV-Ray ground truth.
target_sources(retex-bench PRIVATE volume_bench.cpp)
target_link_libraries(retex-bench PRIVATE retex_volume)
# Colorization (lib/pipelines/colorize, issue 23): view descriptors, flattening vs true shading, stage timings.
target_sources(retex-bench PRIVATE colorize_bench.cpp)
target_link_libraries(retex-bench PRIVATE retex_colorize)
# Shape diameter function and segmentation (lib/geom/sdf, issue 23 item 4) beside CGAL 5.5's
# Surface_mesh_segmentation (the reference, tests/geom/sdf_cgal.cpp).
find_package(CGAL QUIET CONFIG)
target_sources(retex-bench PRIVATE sdf_bench.cpp ${PROJECT_SOURCE_DIR}/tests/geom/sdf_cgal.cpp)
target_link_libraries(retex-bench PRIVATE CGAL::CGAL)
