# The DDS contract (kvp.idl) compiled into C++ types at build time by
# fastddsgen; the generated code lives only in the build tree. Consumers
# include "kvp_idl/kvp.h" and "kvp_idl/kvpPubSubTypes.h" (library kvp_dds_types).
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(KVP_FASTDDSGEN fastddsgen REQUIRED)

set(kvp_idl ${CMAKE_CURRENT_SOURCE_DIR}/kvp.idl)
set(kvp_idl_out ${CMAKE_CURRENT_BINARY_DIR}/generated/kvp_idl)
set(kvp_idl_sources
  ${kvp_idl_out}/kvp.h ${kvp_idl_out}/kvp.cxx
  ${kvp_idl_out}/kvpPubSubTypes.h ${kvp_idl_out}/kvpPubSubTypes.cxx)
# -cs: IDL identifiers are case-insensitive by default, which would make the
# member `pose` of Detection collide with the type `Pose`.
add_custom_command(
  OUTPUT ${kvp_idl_sources}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${kvp_idl_out}
  COMMAND ${KVP_FASTDDSGEN} -cs -replace -d ${kvp_idl_out} ${kvp_idl}
  DEPENDS ${kvp_idl}
  COMMENT "fastddsgen: api/kvp.idl -> C++ DDS types"
  VERBATIM)

add_library(kvp_dds_types STATIC ${kvp_idl_sources})
target_include_directories(kvp_dds_types SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(kvp_dds_types PUBLIC fastrtps fastcdr)
set_target_properties(kvp_dds_types PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The ROS 2 wire types (ros2.idl) for the ros2 DDS profile (docs/ros2.md):
# -typeros2 registers them under ROS 2's DDS type names. Consumers include
# "kvp_ros2_idl/ros2.h" and "kvp_ros2_idl/ros2PubSubTypes.h" (library
# kvp_ros2_types).
set(ros2_idl ${CMAKE_CURRENT_SOURCE_DIR}/ros2.idl)
set(ros2_idl_out ${CMAKE_CURRENT_BINARY_DIR}/generated/kvp_ros2_idl)
set(ros2_idl_sources
  ${ros2_idl_out}/ros2.h ${ros2_idl_out}/ros2.cxx
  ${ros2_idl_out}/ros2PubSubTypes.h ${ros2_idl_out}/ros2PubSubTypes.cxx)
add_custom_command(
  OUTPUT ${ros2_idl_sources}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ros2_idl_out}
  COMMAND ${KVP_FASTDDSGEN} -typeros2 -cs -replace -d ${ros2_idl_out} ${ros2_idl}
  DEPENDS ${ros2_idl}
  COMMENT "fastddsgen: api/ros2.idl -> C++ ROS 2 wire types"
  VERBATIM)

add_library(kvp_ros2_types STATIC ${ros2_idl_sources})
target_include_directories(kvp_ros2_types SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(kvp_ros2_types PUBLIC fastrtps fastcdr)
set_target_properties(kvp_ros2_types PROPERTIES POSITION_INDEPENDENT_CODE ON)
