kvp_module(knowledge DEPS kvp_core)
