find_package(nlohmann_json REQUIRED)

# Results are nlohmann::ordered_json values up to the HTTP and CLI edges, so
# the JSON library is part of this module's interface.
kvp_module(knowledge
  SOURCES
    domain.cpp lexer.cpp parser.cpp kvp_parser.cpp pks_reader.cpp xml.cpp pddl.cpp sexp.cpp
    world_pddl.cpp world_ground.cpp world_check.cpp
    grounding.cpp relevance.cpp task.cpp footprint.cpp
    plan.cpp validate.cpp improve.cpp reorder.cpp solve.cpp report.cpp report_html.cpp
    heuristics/relaxed_plan.cpp
    pddl_export.cpp
    search/search.cpp search/search_common.cpp search/depth_first.cpp search/best_first.cpp
    search/belief_search.cpp search/external.cpp search/portfolio.cpp
  DEPS kvp_core nlohmann_json::nlohmann_json)
