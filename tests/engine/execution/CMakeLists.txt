find_package(nlohmann_json REQUIRED)

kvp_test(execution_test
  SOURCES executor_test.cpp
  LIBS kvp_execution nlohmann_json::nlohmann_json
  LABEL unit)
