# Tests of lib/pipelines/volume (Owada et al. volumetric illustration) and the cuts of lib/geom/cut.
retex_add_test(NAME volume_tests
  SOURCES volume_test.cpp cut_test.cpp ground_truth_test.cpp
  LIBS retex_volume retex_io)
# The browser interface's server (lib/pipelines/volume/server.h) through an HTTP client.
retex_add_test(NAME volume_serve_tests
  SOURCES server_test.cpp
  LIBS retex_volume_server retex_io PkgConfig::RETEX_HTTPLIB)
# The browser interface end to end in headless Chromium (Debian chromium + chromium-driver +
# python3-selenium, which Debian installs for /usr/bin/python3); skipped (77) when absent.
find_program(RETEX_SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT RETEX_SYSTEM_PYTHON3)
  set(RETEX_SYSTEM_PYTHON3 python3)
endif()
add_test(NAME volume_browser_e2e
  COMMAND ${RETEX_SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.py --retex $<TARGET_FILE:retex>
          --source ${PROJECT_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/browser_e2e)
set_tests_properties(volume_browser_e2e PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
add_dependencies(volume_serve_tests retex)
