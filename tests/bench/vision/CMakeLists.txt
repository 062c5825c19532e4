kvp_bench(vision_bench
  SOURCES vision_bench.cpp
  LIBS kvp_vision kvp_scene_camera benchmark::benchmark)
