# The viewer in a browser (label ui, tests/ui/viewer_test.mjs): Debian's
# chromium driven by puppeteer-core (both installed by deploy/setup.sh),
# against kvp-server with the fake robot and vision (DDS domain 194). Node,
# chromium and puppeteer-core are looked up when the test runs.
find_program(KVP_NODE node)
if(NOT KVP_NODE)
  message(STATUS "node not found: the viewer's browser test is left out (deploy/setup.sh installs it)")
  return()
endif()
add_test(NAME ui.viewer COMMAND ${KVP_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.mjs)
set_tests_properties(ui.viewer PROPERTIES
  LABELS ui
  TIMEOUT 300
  ENVIRONMENT "KVP_BIN=${PROJECT_BINARY_DIR}/bin;KVP_SOURCE=${PROJECT_SOURCE_DIR};KVP_OUT=${CMAKE_CURRENT_BINARY_DIR}"
  PASS_REGULAR_EXPRESSION "viewer test passed"
  FAIL_REGULAR_EXPRESSION "FAIL ")
