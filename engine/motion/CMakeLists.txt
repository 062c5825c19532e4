# OMPL stays private to this module (planner.cpp). Its include list carries
# /usr/include, which must not become a -isystem directory (it breaks
# #include_next in the C++ library), so only OMPL's own folder is used.
find_package(ompl REQUIRED)
set(kvp_ompl_includes ${OMPL_INCLUDE_DIRS})
list(REMOVE_ITEM kvp_ompl_includes /usr/include)

kvp_module(motion
  SOURCES arm_body.cpp arm_checker.cpp path.cpp planner.cpp swept_volume.cpp trajectory.cpp
  DEPS kvp_kinematics kvp_collision
  PRIVATE_DEPS ${OMPL_LIBRARIES})
target_include_directories(kvp_motion SYSTEM PRIVATE ${kvp_ompl_includes})
