kvp_bench(bench_motion
  SOURCES bench_motion.cpp
  LIBS kvp_motion)
