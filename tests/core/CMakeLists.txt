retex_add_test(NAME core_tests SOURCES core_test.cpp hardening_test.cpp LIBS retex_core)
