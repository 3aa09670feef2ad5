retex_add_test(NAME video_tests
  SOURCES trajectory_test.cpp
  LIBS retex_video)
