# libkvpclient: the typed C++ client of the HTTP API (kvp_client.h), and
# kvpctl over it. httplib stays private to the library.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)

add_library(kvp_client STATIC kvp_client.cpp)
set_target_properties(kvp_client PROPERTIES OUTPUT_NAME kvpclient POSITION_INDEPENDENT_CODE ON)
target_include_directories(kvp_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# kvp_core for its JSON reader (kvp::parseJson: nesting and numbers bounded).
target_link_libraries(kvp_client PUBLIC nlohmann_json::nlohmann_json PRIVATE kvp_core PkgConfig::HTTPLIB)
kvp_warnings(kvp_client)

add_executable(kvpctl kvpctl.cpp)
target_link_libraries(kvpctl PRIVATE kvp_client kvp_core CLI11::CLI11)
kvp_warnings(kvpctl)
