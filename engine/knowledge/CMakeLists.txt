find_package(nlohmann_json REQUIRED)

kvp_module(knowledge
  SOURCES domain.cpp lexer.cpp parser.cpp task.cpp
  DEPS kvp_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
