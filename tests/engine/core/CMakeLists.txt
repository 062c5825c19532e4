find_package(spdlog REQUIRED)
kvp_test(core_test
  SOURCES error_test.cpp timing_test.cpp log_test.cpp
  LIBS kvp_core spdlog::spdlog
  LABEL unit)
