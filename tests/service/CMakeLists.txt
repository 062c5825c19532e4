# Service tests (label `service`): the real kvp-server binary on a free port,
# driven through libkvpclient, raw HTTP and kvpctl; and the OpenAPI spec
# checked by a real validator (Redocly CLI, installed by deploy/setup.sh into
# build/tools/npm).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(yaml-cpp REQUIRED)
find_package(SQLite3 REQUIRED)

kvp_test(service_test
  SOURCES service_test.cpp
  LIBS kvp_client PkgConfig::HTTPLIB yaml-cpp
  LABEL service)
target_compile_definitions(service_test PRIVATE
  KVP_SERVER_BIN="$<TARGET_FILE:kvp_server>"
  KVPCTL_BIN="$<TARGET_FILE:kvpctl>")
add_dependencies(service_test kvp_server kvpctl kvp_ui)

kvp_test(restart_test SOURCES restart_test.cpp LIBS kvp_client kvp_server_lib SQLite::SQLite3 LABEL service)
target_compile_definitions(restart_test PRIVATE KVP_SERVER_BIN="$<TARGET_FILE:kvp_server>")
add_dependencies(restart_test kvp_server)

find_package(OpenSSL REQUIRED)
kvp_test(hostile_http_test SOURCES hostile_http_test.cpp LIBS OpenSSL::SSL LABEL service)
target_compile_definitions(hostile_http_test PRIVATE KVP_SERVER_BIN="$<TARGET_FILE:kvp_server>")
add_dependencies(hostile_http_test kvp_server kvp_ui)  # kvp_ui: /ui/ files the never-reading client asks for

# Mixed traffic for KVP_SOAK_SECONDS (60 by default) with the server's RSS
# sampled (label soak).
kvp_test(soak_test SOURCES soak_test.cpp LIBS kvp_client kvp_core LABEL soak)
target_compile_definitions(soak_test PRIVATE KVP_SERVER_BIN="$<TARGET_FILE:kvp_server>")
add_dependencies(soak_test kvp_server)

# The PostgreSQL store against a PostgreSQL server each test starts for
# itself (initdb, pg_ctl on a free loopback port), and kvp-server on it.
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)
find_package(nlohmann_json REQUIRED)
kvp_test(postgres_store_test
  SOURCES postgres_store_test.cpp
  LIBS kvp_server_lib PkgConfig::PQXX PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  LABEL service)
target_compile_definitions(postgres_store_test PRIVATE KVP_SERVER_BIN="$<TARGET_FILE:kvp_server>")
add_dependencies(postgres_store_test kvp_server)

# The validator is looked up when the test runs, so a build configured before
# setup.sh installed it still finds it.
add_test(NAME service.openapi_lint
  COMMAND sh -c "r=\"$1/build/tools/npm/node_modules/.bin/redocly\"; if [ ! -x \"$r\" ]; then echo \"redocly not found at $r: run deploy/setup.sh\"; exit 1; fi; exec \"$r\" lint --format=stylish \"$1/api/openapi.yaml\"" sh ${PROJECT_SOURCE_DIR})
set_tests_properties(service.openapi_lint PROPERTIES LABELS service TIMEOUT 120)
