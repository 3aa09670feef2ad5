retex_add_test(NAME cl_tests
  SOURCES context_test.cpp device_test.cpp kernel_source_test.cpp program_cache_test.cpp
  LIBS retex_cl)
