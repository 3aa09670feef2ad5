retex_add_test(NAME video_tests
  SOURCES track_test.cpp
  LIBS retex_video)
