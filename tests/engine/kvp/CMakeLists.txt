find_package(nlohmann_json REQUIRED)

kvp_test(kvp_test
  SOURCES scene_test.cpp scene_problem_test.cpp bartender_test.cpp session_test.cpp schedule_test.cpp
  LIBS kvp_kvp nlohmann_json::nlohmann_json
  LABEL unit)

# models/bartender/generate.py reproduces the committed files byte for byte.
add_test(NAME kvp.bartender_generator
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_generator.py ${PROJECT_SOURCE_DIR})
set_tests_properties(kvp.bartender_generator PROPERTIES LABELS unit)

# Scenes conform to api/schemas/scene.schema.json (python3-jsonschema), and
# the schema rejects what it should.
add_test(NAME kvp.scene_schema
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_scene_schema.py ${PROJECT_SOURCE_DIR})
set_tests_properties(kvp.scene_schema PROPERTIES LABELS unit)
