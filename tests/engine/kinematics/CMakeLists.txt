kvp_test(kinematics_test
  SOURCES robot_model_test.cpp fk_test.cpp ik_test.cpp grasp_test.cpp
  LIBS kvp_kinematics
  LABEL unit)
target_compile_definitions(kinematics_test PRIVATE KVP_KIN_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
