# The service benchmark: a wrk script against a real kvp-server, run by hand
# (`cmake --build <dir> --target bench_service`); never run by ctest.
add_custom_target(bench_service
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:kvp_server> 10 ${PROJECT_SOURCE_DIR}
  DEPENDS kvp_server
  USES_TERMINAL
  COMMENT "wrk against kvp-server (tests/bench/service/run.sh)")

# The store's write and read costs, SQLite against memory (bench_store.cpp).
kvp_bench(bench_store SOURCES bench_store.cpp LIBS kvp_server_lib benchmark::benchmark)
