kvp_module(kinematics DEPS kvp_geometry)
