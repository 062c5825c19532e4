find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)

kvp_module(core
  SOURCES error.cpp timing.cpp log.cpp json_reader.cpp number_text.cpp ros2_name.cpp file_roots.cpp
  DEPS nlohmann_json::nlohmann_json
  PRIVATE_DEPS spdlog::spdlog)
