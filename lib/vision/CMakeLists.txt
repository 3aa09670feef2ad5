# lib/vision: image-side analysis above geom (DESIGN.md §1): the object mask of a photo, view
# estimation over the 60 standard views and shape retrieval by HOG distance. Host code on
# OpenCV; renders go through the geom rasterizer.
add_library(retex_vision
  object_mask.cpp
  view.cpp)
# Texture recovery figures against a known truth (BDS, autocorrelation scale / orientation, the naive
# baseline square), moved down from the transfer (issue 23): they need synth's BDS.
target_sources(retex_vision PRIVATE texture_recovery.cpp)
target_link_libraries(retex_vision PUBLIC retex_synth)
target_link_libraries(retex_vision PUBLIC retex_geom opencv_imgproc opencv_objdetect opencv_calib3d)  # calib3d: view.cpp
retex_warnings(retex_vision)
