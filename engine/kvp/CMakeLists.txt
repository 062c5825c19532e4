find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

kvp_module(kvp
  SOURCES version.cpp json_reader.cpp scene.cpp scene_problem.cpp scene_generate.cpp scene_edit.cpp timing_table.cpp
          session.cpp session_geometry.cpp geometer.cpp scene_externs.cpp motions.cpp
          arm_moves.cpp
  DEPS kvp_knowledge kvp_motion
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

# The `kvp` command line: one executable, one file per command family
# (cli/cmd_*.cpp), each registering its subcommands with cli/command.h.
file(GLOB kvp_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(kvp_cli ${kvp_cli_sources})
set_target_properties(kvp_cli PROPERTIES OUTPUT_NAME kvp)
target_link_libraries(kvp_cli PRIVATE kvp_kvp CLI11::CLI11)
kvp_warnings(kvp_cli)
# Where `kvp scene generate` finds the bartender models by default.
target_compile_definitions(kvp_kvp PRIVATE KVP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
