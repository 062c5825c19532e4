find_package(Bullet REQUIRED)

# Bullet's double-precision build, PRIVATE to this module (see geometry/CMakeLists.txt).
find_library(KVP_BULLETCOLLISION64 NAMES BulletCollision-float64 REQUIRED)
find_library(KVP_LINEARMATH64 NAMES LinearMath-float64 REQUIRED)
if(NOT TARGET kvp_bullet64_collision)
  add_library(kvp_bullet64_collision INTERFACE IMPORTED GLOBAL)
  target_include_directories(kvp_bullet64_collision SYSTEM INTERFACE ${BULLET_ROOT_DIR}/${BULLET_INCLUDE_DIR})
  target_compile_definitions(kvp_bullet64_collision INTERFACE BT_USE_DOUBLE_PRECISION)
  target_link_libraries(kvp_bullet64_collision INTERFACE ${KVP_BULLETCOLLISION64} ${KVP_LINEARMATH64})
endif()

kvp_module(collision
  SOURCES collide.cpp narrow.cpp world.cpp pair_cache.cpp
  DEPS kvp_geometry
  PRIVATE_DEPS kvp_bullet64_collision)
