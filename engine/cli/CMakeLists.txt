# The `kvp` command line: one executable, one file per command family
# (cmd_*.cpp), each registering its subcommands with command.h. The top of
# the layering: it may use every module.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

# A scene seen by its cameras (scene_camera.h): shared by `kvp vision`, the
# kvp-vision node and the vision tests.
add_library(kvp_scene_camera STATIC scene_camera.cpp)
target_include_directories(kvp_scene_camera PUBLIC ${PROJECT_SOURCE_DIR}/engine)
target_link_libraries(kvp_scene_camera PUBLIC kvp_kvp kvp_vision PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(kvp_scene_camera PROPERTIES POSITION_INDEPENDENT_CODE ON)
kvp_warnings(kvp_scene_camera)

file(GLOB kvp_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_executable(kvp_cli ${kvp_cli_sources})
set_target_properties(kvp_cli PROPERTIES OUTPUT_NAME kvp)
target_link_libraries(kvp_cli PRIVATE kvp_kvp kvp_vision kvp_scene_camera CLI11::CLI11 nlohmann_json::nlohmann_json)
kvp_warnings(kvp_cli)
