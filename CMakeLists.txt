cmake_minimum_required(VERSION 3.20)
project(kvp VERSION 0.1.0 LANGUAGES CXX)

option(KVP_BENCH "Build the benchmarks under tests/bench" OFF)
option(KVP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(KVP_TESTS "Build the test suite" ON)
# Warnings are errors in CI (the CI environment sets CI=true) and on request.
if(DEFINED ENV{CI})
  set(kvp_werror_default ON)
else()
  set(kvp_werror_default OFF)
endif()
option(KVP_WERROR "Treat compiler warnings as errors" ${kvp_werror_default})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(KvpTargets)

enable_testing()

add_subdirectory(engine)
add_subdirectory(api)
add_subdirectory(server)
add_subdirectory(client)
if(KVP_TESTS)
  add_subdirectory(tests)
endif()
