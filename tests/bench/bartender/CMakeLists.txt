kvp_bench(bench_bartender SOURCES bench_bartender.cpp LIBS kvp_kvp)
