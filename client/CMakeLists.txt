# libkvpclient (HTTP), kvpctl, libkvpdriver (DDS) (see README.md).

# --- DDS (issue 8) -----------------------------------------------------------
# kvp_dds: the KVP topics over Fast DDS with plain C++ samples (client/dds),
# shared by the server's DDS bridge and libkvpdriver.
add_library(kvp_dds STATIC dds/dds.cpp dds/validate.cpp)
target_include_directories(kvp_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kvp_dds PUBLIC kvp_core PRIVATE kvp_dds_types)
set_target_properties(kvp_dds PROPERTIES POSITION_INDEPENDENT_CODE ON)
kvp_warnings(kvp_dds)

# libkvpdriver: the library a robot controller or vision node links
# (client/driver/driver.h).
add_library(kvp_driver STATIC driver/driver.cpp)
set_target_properties(kvp_driver PROPERTIES OUTPUT_NAME kvpdriver POSITION_INDEPENDENT_CODE ON)
target_include_directories(kvp_driver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kvp_driver PUBLIC kvp_dds)
kvp_warnings(kvp_driver)

# kvp_ros2: ROS 2 robots over plain DDS (client/ros2/ros2.h, docs/ros2.md):
# ROS 2's topic, service and action conventions on a kvp_dds participant,
# with the wire types of api/ros2.idl.
add_library(kvp_ros2 STATIC ros2/ros2.cpp ros2/wire.cpp)
target_include_directories(kvp_ros2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kvp_ros2 PUBLIC kvp_dds PRIVATE kvp_ros2_types)
set_target_properties(kvp_ros2 PROPERTIES POSITION_INDEPENDENT_CODE ON)
kvp_warnings(kvp_ros2)
# The ROS 2 endpoints of a scene's robots (client/ros2/scene_endpoints.h).
add_library(kvp_ros2_scene STATIC ros2/scene_endpoints.cpp)
target_link_libraries(kvp_ros2_scene PUBLIC kvp_ros2 kvp_kvp)
set_target_properties(kvp_ros2_scene PROPERTIES POSITION_INDEPENDENT_CODE ON)
kvp_warnings(kvp_ros2_scene)

# --- HTTP (issue 7) ----------------------------------------------------------
# libkvpclient and kvpctl (client/http).
add_subdirectory(http)

# kvp-server's DDS bridge (server/dds_bridge.*: RobotPort and VisionPort over
# kvp_dds, the DDS world model). Defined here beside kvp_dds so that it builds
# and is tested (tests/e2e) before kvp_server_lib links it.
find_package(nlohmann_json REQUIRED)
add_library(kvp_dds_bridge STATIC ${PROJECT_SOURCE_DIR}/server/dds_bridge.cpp
                                  ${PROJECT_SOURCE_DIR}/server/dds_executions.cpp
                                  ${PROJECT_SOURCE_DIR}/server/scene_detections.cpp)
target_include_directories(kvp_dds_bridge PUBLIC ${PROJECT_SOURCE_DIR})
find_package(spdlog REQUIRED)
target_link_libraries(kvp_dds_bridge PUBLIC kvp_dds kvp_ros2_scene kvp_execution PRIVATE nlohmann_json::nlohmann_json spdlog::spdlog)
set_target_properties(kvp_dds_bridge PROPERTIES POSITION_INDEPENDENT_CODE ON)
kvp_warnings(kvp_dds_bridge)

# --- Perception --------------------------------------------------------------
# kvp-vision: the vision node (client/vision), on libkvpdriver and the
# engine's vision module.
find_package(OpenCV REQUIRED COMPONENTS videoio)
find_package(CLI11 REQUIRED)
add_executable(kvp_vision_node vision/kvp_vision.cpp)
set_target_properties(kvp_vision_node PROPERTIES OUTPUT_NAME kvp-vision)
target_link_libraries(kvp_vision_node PRIVATE kvp_driver kvp_scene_camera opencv_videoio CLI11::CLI11)
kvp_warnings(kvp_vision_node)
