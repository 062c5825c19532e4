find_package(PkgConfig REQUIRED)
pkg_check_modules(FCL REQUIRED IMPORTED_TARGET fcl)
kvp_bench(volumes_bench
  SOURCES volumes_bench.cpp
  LIBS kvp_collision kvp_geometry PkgConfig::FCL)
target_include_directories(volumes_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/engine/collision)
