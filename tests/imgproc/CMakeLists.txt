retex_add_test(NAME imgproc_tests
  SOURCES color_test.cpp pyramid_test.cpp resample_test.cpp
  LIBS retex_imgproc)
