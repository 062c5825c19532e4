kvp_module(vision DEPS kvp_geometry)
