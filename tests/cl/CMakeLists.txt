retex_add_test(NAME cl_tests
  SOURCES context_test.cpp device_test.cpp kernel_source_test.cpp program_cache_test.cpp
  LIBS retex_cl)
# Issue 19: every kernel builds without a warning (a helper run in a child process, so the
# device compiler's stderr can be captured), and where build logs go.
add_executable(cl_kernel_build_check kernel_build_check.cpp)
target_link_libraries(cl_kernel_build_check PRIVATE retex_cl)
retex_warnings(cl_kernel_build_check)
retex_add_test(NAME cl_build_tests SOURCES kernel_build_test.cpp LIBS retex_cl)
target_compile_definitions(cl_build_tests PRIVATE RETEX_KERNEL_BUILD_CHECK="$<TARGET_FILE:cl_kernel_build_check>")
add_dependencies(cl_build_tests cl_kernel_build_check)
