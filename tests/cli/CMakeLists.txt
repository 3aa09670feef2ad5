# End-to-end tests of the `retex` binary (run as a subprocess through runCommand).
retex_add_test(NAME cli_tests SOURCES cli_test.cpp render_test.cpp LIBS retex_io)
add_dependencies(cli_tests retex)
# `retex uv` end to end.
retex_add_test(NAME cli_uv_tests SOURCES uv_test.cpp LIBS retex_io)
add_dependencies(cli_uv_tests retex)
