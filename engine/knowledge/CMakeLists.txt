find_package(nlohmann_json REQUIRED)

kvp_module(knowledge
  SOURCES
    domain.cpp lexer.cpp parser.cpp pddl.cpp sexp.cpp world.cpp task.cpp footprint.cpp plan.cpp validate.cpp report.cpp
    heuristics/relaxed_plan.cpp
    pddl_export.cpp search/external.cpp
    search/search_common.cpp search/depth_first.cpp search/best_first.cpp
  DEPS kvp_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
