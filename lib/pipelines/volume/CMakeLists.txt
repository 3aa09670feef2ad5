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
