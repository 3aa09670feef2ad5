# Layers, bottom to top (each depends only on layers listed before it):
#   core -> cl -> io -> imgproc -> geom -> solve -> synth -> video -> vision -> pipelines
# (io does not use cl; see docs/architecture.md)
foreach(module core cl io imgproc geom solve synth video vision pipelines)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
# lib/batch sits above the pipelines (it runs retex commands; docs/architecture.md).
add_subdirectory(batch)
