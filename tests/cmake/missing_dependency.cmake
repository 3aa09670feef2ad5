# Configures the project with one dependency hidden and checks that configure
# fails naming the Debian package to install.
#   cmake -DSOURCE_DIR=... -DWORK_DIR=... -DPACKAGE=TinyGLTF -DDEBIAN=libtinygltf-dev -P missing_dependency.cmake
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(
  COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR} -DCMAKE_DISABLE_FIND_PACKAGE_${PACKAGE}=ON
          -DRETEX_BUILD_TESTS=OFF -DRETEX_BUILD_BENCH=OFF
  RESULT_VARIABLE rc
  OUTPUT_VARIABLE out
  ERROR_VARIABLE err)
file(REMOVE_RECURSE ${WORK_DIR})
if(rc EQUAL 0)
  message(FATAL_ERROR "configure succeeded although ${PACKAGE} was hidden")
endif()
string(FIND "${err}${out}" "apt-get install ${DEBIAN}" at)
if(at EQUAL -1)
  message(FATAL_ERROR "configure failed without naming '${DEBIAN}':\n${err}")
endif()
message(STATUS "configure without ${PACKAGE} names ${DEBIAN}: ok")
