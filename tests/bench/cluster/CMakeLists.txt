# Replicas on one PostgreSQL store: the database queue's overhead per plan,
# and plan throughput with 1, 2 and 3 replicas (bench_cluster.cpp). Run by
# hand: bench_cluster [seconds] [clients] [samples].
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(nlohmann_json REQUIRED)
kvp_bench(bench_cluster SOURCES bench_cluster.cpp LIBS PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
target_compile_definitions(bench_cluster PRIVATE
  KVP_BINARY_DIR="${PROJECT_BINARY_DIR}" KVP_SERVER_BIN="$<TARGET_FILE:kvp_server>")
add_dependencies(bench_cluster kvp_server)
