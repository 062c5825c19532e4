kvp_bench(bench_pddl SOURCES bench_pddl.cpp LIBS kvp_knowledge)
