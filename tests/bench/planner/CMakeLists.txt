kvp_bench(bench_planner SOURCES bench_planner.cpp LIBS kvp_knowledge)
