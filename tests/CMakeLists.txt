# Shared helpers for every test executable (data dir lookup, temp dirs, running the CLI).
add_library(retex_test_support STATIC support/test_support.cpp support/catch_main.cpp)
target_include_directories(retex_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/lib)
target_link_libraries(retex_test_support PUBLIC Catch2::Catch2 retex_core)
target_compile_definitions(retex_test_support PUBLIC
  RETEX_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RETEX_TEST_BINARY_DIR="${PROJECT_BINARY_DIR}")
retex_warnings(retex_test_support)

foreach(module core cl io imgproc geom solve synth video vision pipelines cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

# Configure-time check: a missing dependency names its Debian package.
foreach(dep "TinyGLTF:libtinygltf-dev" "OpenEXR:libopenexr-dev" "OpenMesh:libopenmesh-dev")
  string(REPLACE ":" ";" pair ${dep})
  list(GET pair 0 package)
  list(GET pair 1 debian)
  add_test(NAME "configure without ${package} names ${debian}"
    COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/missing-${package} -DPACKAGE=${package} -DDEBIAN=${debian}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/missing_dependency.cmake)
endforeach()
# retex batch (issue 25).
add_subdirectory(batch)
