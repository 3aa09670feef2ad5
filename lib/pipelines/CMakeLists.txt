# One folder per published system (DESIGN.md §1), each its own library.
foreach(pipeline retexture transfer colorize volume)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${pipeline}/CMakeLists.txt)
    add_subdirectory(${pipeline})
  endif()
endforeach()
