# lib/vision: the object mask of a photo, view estimation and shape retrieval.
retex_add_test(NAME vision_tests SOURCES object_mask_test.cpp view_test.cpp LIBS retex_vision)
retex_add_test(NAME texture_recovery_tests SOURCES texture_recovery_test.cpp LIBS retex_vision retex_io)
