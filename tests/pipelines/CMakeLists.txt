# Tests of each pipeline, mirroring lib/pipelines.
foreach(pipeline retexture transfer colorize volume)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${pipeline}/CMakeLists.txt)
    add_subdirectory(${pipeline})
  endif()
endforeach()
