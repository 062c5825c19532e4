# The fake robot and the fake vision (built on libkvpdriver): processes that
# stand in for real drivers in the e2e tests and the demo.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

add_executable(kvp_fake_robot fake_robot.cpp)
set_target_properties(kvp_fake_robot PROPERTIES OUTPUT_NAME kvp-fake-robot)
target_link_libraries(kvp_fake_robot PRIVATE kvp_driver kvp_ros2_scene kvp_kvp CLI11::CLI11)
kvp_warnings(kvp_fake_robot)

add_executable(kvp_fake_vision fake_vision.cpp)
set_target_properties(kvp_fake_vision PROPERTIES OUTPUT_NAME kvp-fake-vision)
target_link_libraries(kvp_fake_vision PRIVATE kvp_driver kvp_kvp CLI11::CLI11 nlohmann_json::nlohmann_json)
kvp_warnings(kvp_fake_vision)
