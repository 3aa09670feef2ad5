retex_add_test(NAME video_tests
  SOURCES flow_test.cpp track_test.cpp trajectory_test.cpp
  LIBS retex_video opencv_imgcodecs)
