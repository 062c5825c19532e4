find_package(spdlog REQUIRED)

kvp_module(core
  SOURCES error.cpp timing.cpp log.cpp
  PRIVATE_DEPS spdlog::spdlog)
