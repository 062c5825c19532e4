# kvp-server: the HTTP/JSON service (see README.md). cpp-httplib has no CMake
# package on Debian: pkg-config only. It stays private to kvp_server_http.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(nlohmann_json REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)  # TLS: server/http_connection.cpp
# libpqxx (the PostgreSQL store): pkg-config only on Debian.
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx)

add_library(kvp_server_lib STATIC
  http.cpp http_connection.cpp config.cpp metrics.cpp request_body.cpp model_roots.cpp scene_store.cpp
  scene_registry.cpp plan_queue.cpp
  routes_plan.cpp routes_scene.cpp routes_check.cpp routes_execution.cpp routes_events.cpp routes_ui.cpp
  volume_json.cpp service.cpp
  store_memory.cpp store_sqlite.cpp store_postgres.cpp)
target_include_directories(kvp_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(kvp_server_lib
  PUBLIC kvp_kvp kvp_dds_bridge  # kvp_dds_bridge: client/CMakeLists.txt (the execution routes over DDS)
  PRIVATE PkgConfig::HTTPLIB nlohmann_json::nlohmann_json yaml-cpp spdlog::spdlog Threads::Threads SQLite::SQLite3
          PkgConfig::PQXX OpenSSL::SSL)
kvp_warnings(kvp_server_lib)

add_executable(kvp_server main.cpp)
set_target_properties(kvp_server PROPERTIES OUTPUT_NAME kvp-server)
target_link_libraries(kvp_server PRIVATE kvp_server_lib CLI11::CLI11 spdlog::spdlog Threads::Threads)
kvp_warnings(kvp_server)
