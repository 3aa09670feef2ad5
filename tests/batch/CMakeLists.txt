# lib/batch (manifest, hashes, locks, scheduler) and `retex batch` end to end (issue 25).
retex_add_test(NAME batch_tests SOURCES manifest_test.cpp LIBS retex_batch)
retex_add_test(NAME cli_batch_tests SOURCES batch_cli_test.cpp LIBS retex_batch retex_io)
target_include_directories(cli_batch_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/cli)
add_dependencies(cli_batch_tests retex)
# The manifest's JSON Schema (docs/batch.md) against docs/examples/ and bad manifests (python3-jsonschema).
add_test(NAME batch_schema_examples COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_schema.py ${PROJECT_SOURCE_DIR})
