kvp_test(motion_test
  SOURCES trajectory_test.cpp swept_volume_test.cpp planner_test.cpp
  LIBS kvp_motion
  LABEL unit)
