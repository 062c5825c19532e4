kvp_module(motion DEPS kvp_kinematics kvp_collision)
