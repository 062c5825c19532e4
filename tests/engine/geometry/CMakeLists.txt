kvp_test(geometry_test
  SOURCES convex_test.cpp mesh_test.cpp decompose_test.cpp volume_cache_test.cpp test_meshes.cpp
  LIBS kvp_geometry
  LABEL unit)
