kvp_module(execution DEPS kvp_kvp)
