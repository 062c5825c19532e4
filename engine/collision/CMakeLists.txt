kvp_module(collision DEPS kvp_geometry)
