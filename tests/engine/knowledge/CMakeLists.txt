find_package(nlohmann_json REQUIRED)

kvp_test(knowledge_test
  SOURCES parser_test.cpp inference_test.cpp search_test.cpp validate_test.cpp improve_test.cpp heuristic_test.cpp domains_test.cpp pddl_test.cpp world_test.cpp export_test.cpp shared_test.cpp report_html_test.cpp
  LIBS kvp_knowledge nlohmann_json::nlohmann_json
  LABEL unit)

# Plans the CLI prints conform to api/schemas/plan.schema.json (checked with
# Debian's python3-jsonschema, a real JSON Schema validator).
add_test(NAME knowledge.plan_schema
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_plan_schema.py
                 $<TARGET_FILE:kvp_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(knowledge.plan_schema PROPERTIES LABELS unit)
