include_guard(GLOBAL)
find_package(Catch2 QUIET)
retex_require(Catch2_FOUND "Catch2 v2" "catch2")
include(Catch)

# retex_add_test(NAME module_tests SOURCES a.cpp b.cpp LIBS retex_io)
# One executable per module; every TEST_CASE becomes its own CTest test.
function(retex_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE retex_test_support ${T_LIBS})
  retex_warnings(${T_NAME})
  catch_discover_tests(${T_NAME}
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    PROPERTIES ENVIRONMENT "RETEX_SOURCE_DIR=${PROJECT_SOURCE_DIR};RETEX_BINARY_DIR=${PROJECT_BINARY_DIR}"
    DISCOVERY_TIMEOUT 60
    # A test name that matches no case (CTest cuts names at ";") must fail, not pass empty.
    EXTRA_ARGS --warn NoTests)
endfunction()
