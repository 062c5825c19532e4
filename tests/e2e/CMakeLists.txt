# End-to-end tests over DDS (label e2e). Each test uses its own DDS domain id
# so that the suite can run in parallel.
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../fakes ${CMAKE_CURRENT_BINARY_DIR}/../fakes)

# The DDS loopback tests need the fakes built first.
kvp_test(dds_e2e_test
  SOURCES dds_e2e_test.cpp
  LIBS kvp_dds_bridge
  LABEL e2e)
add_dependencies(dds_e2e_test kvp_fake_robot kvp_fake_vision)

# Interoperability with another DDS implementation: a driver in C on Cyclone
# DDS (types from api/kvp.idl by Cyclone's idlc) against kvp_dds. Cyclone is
# a test-only dependency (deploy/setup.sh installs it); without it the test
# is left out with a message.
find_program(KVP_IDLC idlc)
find_library(KVP_DDSC ddsc)
find_path(KVP_DDSC_INCLUDE dds/dds.h)
if(KVP_IDLC AND KVP_DDSC AND KVP_DDSC_INCLUDE)
  enable_language(C)
  set(cyclone_out ${CMAKE_CURRENT_BINARY_DIR}/cyclone_types)
  add_custom_command(
    OUTPUT ${cyclone_out}/kvp.c ${cyclone_out}/kvp.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${cyclone_out}
    COMMAND ${KVP_IDLC} -o ${cyclone_out} ${PROJECT_SOURCE_DIR}/api/kvp.idl
    DEPENDS ${PROJECT_SOURCE_DIR}/api/kvp.idl
    COMMENT "idlc: api/kvp.idl -> C types for Cyclone DDS"
    VERBATIM)
  add_executable(kvp_cyclone_driver cyclone_driver.c ${cyclone_out}/kvp.c)
  set_target_properties(kvp_cyclone_driver PROPERTIES OUTPUT_NAME kvp-cyclone-driver C_STANDARD 11)
  target_include_directories(kvp_cyclone_driver PRIVATE ${cyclone_out} ${KVP_DDSC_INCLUDE})
  target_link_libraries(kvp_cyclone_driver PRIVATE ${KVP_DDSC})

  kvp_test(cyclone_interop_test
    SOURCES cyclone_interop_test.cpp
    LIBS kvp_dds
    LABEL e2e)
  add_dependencies(cyclone_interop_test kvp_cyclone_driver)

  # The ros2 profile against a ROS 2 robot on Cyclone DDS (types of its own,
  # cyclone_ros2.idl, in ROS 2's DDS names), through kvp-server: domain 117.
  add_custom_command(
    OUTPUT ${cyclone_out}/cyclone_ros2.c ${cyclone_out}/cyclone_ros2.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${cyclone_out}
    COMMAND ${KVP_IDLC} -o ${cyclone_out} ${CMAKE_CURRENT_SOURCE_DIR}/cyclone_ros2.idl
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cyclone_ros2.idl
    COMMENT "idlc: tests/e2e/cyclone_ros2.idl -> C ROS 2 types for Cyclone DDS"
    VERBATIM)
  add_executable(kvp_cyclone_ros2_robot cyclone_ros2_robot.c ${cyclone_out}/cyclone_ros2.c)
  set_target_properties(kvp_cyclone_ros2_robot PROPERTIES OUTPUT_NAME kvp-cyclone-ros2-robot C_STANDARD 11)
  target_include_directories(kvp_cyclone_ros2_robot PRIVATE ${cyclone_out} ${KVP_DDSC_INCLUDE})
  target_link_libraries(kvp_cyclone_ros2_robot PRIVATE ${KVP_DDSC})
  kvp_test(ros2_interop_test
    SOURCES ros2_interop_test.cpp
    LIBS kvp_kvp PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
    LABEL e2e)
  add_dependencies(ros2_interop_test kvp_cyclone_ros2_robot kvp_server)
else()
  message(STATUS "Cyclone DDS (idlc, libddsc) not found: the DDS interoperability test is left out")
endif()

# Sample validation (no DDS traffic).
kvp_test(dds_validate_test
  SOURCES dds_validate_test.cpp
  LIBS kvp_dds
  LABEL unit)

# Vision detections as scene edits (server/scene_detections.h): no DDS.
kvp_test(scene_detections_test
  SOURCES scene_detections_test.cpp
  LIBS kvp_dds_bridge
  LABEL unit)

# The whole bartender (geometric plan, execution over DDS, fake robot and
# fake vision) for three truth variants (domains 211-213); with kvp-vision
# on frames rendered from the scene (domains 103, 104); and both arms at
# once, an arm per fake robot (domains 107, 108), and as ROS 2 robots
# (kvp-fake-robot --dds-profile ros2, domain 118).
kvp_test(bartender_e2e_test
  SOURCES bartender_e2e_test.cpp
  LIBS kvp_dds_bridge kvp_ros2_scene kvp_scene_camera nlohmann_json::nlohmann_json
  LABEL e2e)
add_dependencies(bartender_e2e_test kvp_fake_robot kvp_fake_vision kvp_vision_node)

# The DdsBridge's bounded memory (command statuses, sense results) against
# a driver in the same process, over DDS loopback (domains 221, 222).
kvp_test(dds_bridge_test
  SOURCES dds_bridge_test.cpp
  LIBS kvp_dds_bridge kvp_driver
  LABEL e2e)

# server::Executions over the DdsBridge and the fake robot.
kvp_test(executions_test
  SOURCES executions_test.cpp
  LIBS kvp_dds_bridge nlohmann_json::nlohmann_json
  LABEL e2e)
add_dependencies(executions_test kvp_fake_robot)

# The demo path through the real kvp-server binary over HTTP (deploy/demo.sh):
# plan on the scene, execute over DDS on the fake robot, POST /v1/sense,
# detections into the scene, kvpctl's execution commands, 409 without DDS.
kvp_test(server_e2e_test
  SOURCES server_e2e_test.cpp
  LIBS PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABEL e2e)
target_compile_definitions(server_e2e_test PRIVATE KVPCTL_BIN="$<TARGET_FILE:kvpctl>")
add_dependencies(server_e2e_test kvp_server kvp_fake_robot kvp_fake_vision kvpctl)

# The fault campaign (label soak): the real kvp-server with a robot killed,
# stalling, dropping out or rejecting, vision silent, a flood of unknown
# robots on DDS, and a store that cannot write (RLIMIT_FSIZE through
# prlimit(1), an immutable file). Domains 160..165.
find_package(SQLite3 REQUIRED)
kvp_test(fault_test
  SOURCES fault_test.cpp
  LIBS kvp_dds PkgConfig::HTTPLIB nlohmann_json::nlohmann_json SQLite::SQLite3
  LABEL soak)
add_dependencies(fault_test kvp_server kvp_fake_robot)

# The demo itself (deploy/demo.sh, the README's first command) on the built
# binaries: kvp-server over HTTP, kvp-fake-robot, and kvp-vision on a frame
# rendered from the scene's camera with bottle0 and bottle2 empty; it exits 0
# only when exactly those end in the dishwasher. Domain 106. Five times real
# time: the timed overlaps' slack (0.25 s of plan time) is 50 ms of it.
add_test(NAME demo.rendered_vision COMMAND ${PROJECT_SOURCE_DIR}/deploy/demo.sh)
set_tests_properties(demo.rendered_vision PROPERTIES
  LABELS e2e
  TIMEOUT 300
  ENVIRONMENT "KVP_BIN=${PROJECT_BINARY_DIR}/bin;KVP_DEMO_DOMAIN=106;KVP_DEMO_SPEED=5;KVP_DEMO_TRUTH={\"bottle0\": true, \"bottle1\": false, \"bottle2\": true}"
  PASS_REGULAR_EXPRESSION "what kvp-vision saw: 4 bottle\\(s\\): bottle0=empty bottle1=full bottle2=empty bottle3=full.*demo passed")

# The ros2 DDS profile in one process: the DdsBridge against kvp_ros2's
# ControllerServer (FollowJointTrajectory and GripperCommand goals, stops,
# rejections; domains 109, 110, 112..116, 124).
kvp_test(ros2_test
  SOURCES ros2_test.cpp
  LIBS kvp_dds_bridge
  LABEL e2e)
