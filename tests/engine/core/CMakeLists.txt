find_package(spdlog REQUIRED)
kvp_test(core_test
  SOURCES error_test.cpp timing_test.cpp log_test.cpp json_reader_test.cpp number_text_test.cpp ros2_name_test.cpp
  LIBS kvp_core spdlog::spdlog
  LABEL unit)
