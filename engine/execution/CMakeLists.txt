find_package(nlohmann_json REQUIRED)

kvp_module(execution
  SOURCES executor.cpp result.cpp ports.cpp start_waits.cpp
  DEPS kvp_kvp
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
