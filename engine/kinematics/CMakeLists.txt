# urdfdom (and console_bridge, through which it reports errors) stay private.
find_package(urdfdom REQUIRED)

kvp_module(kinematics
  SOURCES robot_model.cpp forward.cpp chain.cpp ik_numerical.cpp ik_ur.cpp grasp.cpp link_volume.cpp
  DEPS kvp_geometry kvp_core
  PRIVATE_DEPS ${urdfdom_LIBRARIES})
target_include_directories(kvp_kinematics SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
