add_library(retex_synth
  patchmatch.cpp patchmatch_ref.cpp
  quilt.cpp quilt_ref.cpp
  metrics.cpp)
target_link_libraries(retex_synth PUBLIC retex_imgproc opencv_photo)  # photo: inpaint.cpp (cv::inpaint)
retex_warnings(retex_synth)
# The twin reproduces the kernels' float sums exactly: no fused multiply-add.
set_source_files_properties(patchmatch_ref.cpp quilt_ref.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
target_sources(retex_synth PRIVATE vote.cpp vote_ref.cpp optimize.cpp inpaint.cpp inpaint_ref.cpp)
target_sources(retex_synth PRIVATE pixel.cpp pixel_ref.cpp pixel_plan.cpp)
target_sources(retex_synth PRIVATE period.cpp)  # repeating-pattern detection (issue 20)
target_sources(retex_synth PRIVATE maxflow.cpp)  # Boykov-Kolmogorov max-flow of the inpaint relabelling (issue 20 item 5)
