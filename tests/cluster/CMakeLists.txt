# Cluster tests (label `cluster`): kvp-server replicas on a PostgreSQL server
# each test starts for itself, nginx in front with deploy/nginx/kvp.conf, and
# kvp-fake-robot on a DDS domain of their own (121). Both servers come from
# deploy/setup.sh (postgresql, nginx).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
find_package(nlohmann_json REQUIRED)

kvp_test(cluster_test
  SOURCES cluster_test.cpp
  LIBS PkgConfig::PQXX PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABEL cluster)
# tests/service/server_process.h (included by postgres_server.h) names the binary.
target_compile_definitions(cluster_test PRIVATE KVP_SERVER_BIN="$<TARGET_FILE:kvp_server>")
add_dependencies(cluster_test kvp_server kvp_fake_robot)
