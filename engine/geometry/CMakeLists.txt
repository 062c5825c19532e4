find_package(Eigen3 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)
find_package(Bullet REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json REQUIRED)

# KVP uses Bullet's double-precision build (the "-float64" libraries, with
# BT_USE_DOUBLE_PRECISION) so that hulls and distances keep 1e-12 relative
# accuracy; no KVP program may also link the single-precision build.
# Here only LinearMath (btConvexHullComputer) and HACD are used, both PRIVATE.
find_library(KVP_LINEARMATH64 NAMES LinearMath-float64 REQUIRED)
find_library(KVP_HACD NAMES HACD REQUIRED)
if(NOT TARGET kvp_bullet64_math)
  add_library(kvp_bullet64_math INTERFACE IMPORTED GLOBAL)
  target_include_directories(kvp_bullet64_math SYSTEM INTERFACE ${BULLET_ROOT_DIR}/${BULLET_INCLUDE_DIR})
  target_compile_definitions(kvp_bullet64_math INTERFACE BT_USE_DOUBLE_PRECISION)
  target_link_libraries(kvp_bullet64_math INTERFACE ${KVP_LINEARMATH64})
endif()

kvp_module(geometry
  SOURCES convex.cpp quickhull.cpp mesh.cpp decompose.cpp volume_cache.cpp view_cone.cpp
  DEPS kvp_core Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS kvp_bullet64_math ${KVP_HACD} assimp::assimp spdlog::spdlog)
