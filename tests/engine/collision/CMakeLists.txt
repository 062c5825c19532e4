# FCL is the oracle here and nowhere else (tests and benchmarks only).
find_package(PkgConfig REQUIRED)
pkg_check_modules(FCL REQUIRED IMPORTED_TARGET fcl)
kvp_test(collision_test
  SOURCES collide_test.cpp world_test.cpp fcl_oracle_test.cpp
  LIBS kvp_collision PkgConfig::FCL
  LABEL unit)
