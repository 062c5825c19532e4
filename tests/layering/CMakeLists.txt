# The include-layering check over the real engine tree, and a proof that it
# fails on a deliberate violation (WILL_FAIL) and passes a clean fixture.
set(check ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.py)
add_test(NAME layering.engine COMMAND ${Python3_EXECUTABLE} ${check} ${PROJECT_SOURCE_DIR}/engine)
add_test(NAME layering.detects_violation
         COMMAND ${Python3_EXECUTABLE} ${check} ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/violation/engine)
set_tests_properties(layering.detects_violation PROPERTIES
  PASS_REGULAR_EXPRESSION "module 'geometry' includes \"knowledge/formula.h\"")
add_test(NAME layering.clean_fixture
         COMMAND ${Python3_EXECUTABLE} ${check} ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/clean/engine)
set_tests_properties(layering.engine layering.detects_violation layering.clean_fixture PROPERTIES LABELS unit)
