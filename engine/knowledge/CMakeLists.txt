find_package(nlohmann_json REQUIRED)

kvp_module(knowledge
  SOURCES
    domain.cpp lexer.cpp parser.cpp kvp_parser.cpp pks_reader.cpp xml.cpp pddl.cpp sexp.cpp world_pddl.cpp world_ground.cpp world_check.cpp grounding.cpp task.cpp footprint.cpp plan.cpp validate.cpp report.cpp
    heuristics/relaxed_plan.cpp
    pddl_export.cpp search/external.cpp
    search/search.cpp search/search_common.cpp search/depth_first.cpp search/best_first.cpp search/belief_search.cpp
  DEPS kvp_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
