# The deployment files in deploy/ checked as far as the tools here allow
# (check_deploy.py; nginx and haproxy from deploy/setup.sh).
add_test(NAME deploy.check
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_deploy.py ${PROJECT_SOURCE_DIR} $<TARGET_FILE:kvp_server>)
set_tests_properties(deploy.check PROPERTIES LABELS service TIMEOUT 60)
