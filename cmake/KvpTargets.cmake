# Helpers shared by every KVP target: warnings, sanitizers, test registration.

# The real robot descriptions, meshes and planning benchmarks the tests and
# benchmarks use; they are not part of the project.
set(KVP_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH
    "directory with the shared models/ and benchmarks/ the tests use")
if(NOT IS_DIRECTORY "${KVP_SHARED_DIR}/models" OR NOT IS_DIRECTORY "${KVP_SHARED_DIR}/benchmarks")
  message(WARNING "KVP_SHARED_DIR=${KVP_SHARED_DIR} has no models/ and benchmarks/: the tests that use "
                  "the shared robots and benchmarks will fail (set -DKVP_SHARED_DIR=...)")
endif()

# kvp_warnings(target): the project's warning set; errors when KVP_WERROR is on.
function(kvp_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  # GCC 12 reports -Wrestrict false positives inside libstdc++ for ordinary
  # std::string concatenation at -O2/-O3 (GCC bug 105329).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  if(KVP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(KVP_SANITIZE)
    # GCC's flow analysis under the sanitizers reports maybe-uninitialized
    # inside libstdc++ (std::regex's std::function states): not KVP's.
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
      $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(KVP_FUZZ)
    # Coverage for libFuzzer in every KVP library; the fuzz targets link the
    # fuzzer's main (tests/fuzz).
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# kvp_module(NAME SOURCES ... DEPS ... PRIVATE_DEPS ...): the library kvp_NAME
# for the engine module in engine/NAME. DEPS are other kvp_* modules (the
# arrows of docs/design.md); PRIVATE_DEPS the third-party libraries it wraps.
function(kvp_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  if(NOT ARG_SOURCES)
    # A module that is, so far, only interfaces (headers).
    add_library(kvp_${name} INTERFACE)
    add_library(kvp::${name} ALIAS kvp_${name})
    target_include_directories(kvp_${name} INTERFACE ${PROJECT_SOURCE_DIR}/engine)
    target_link_libraries(kvp_${name} INTERFACE ${ARG_DEPS})
    return()
  endif()
  add_library(kvp_${name} STATIC ${ARG_SOURCES})
  add_library(kvp::${name} ALIAS kvp_${name})
  target_include_directories(kvp_${name} PUBLIC ${PROJECT_SOURCE_DIR}/engine)
  target_link_libraries(kvp_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(kvp_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  kvp_warnings(kvp_${name})
endfunction()

# kvp_test(NAME SOURCES ... LIBS ... LABEL unit|service|e2e): one GoogleTest
# binary whose tests CTest discovers, each labelled.
function(kvp_test name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    KVP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    KVP_SHARED_DIR="${KVP_SHARED_DIR}"
    KVP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  kvp_warnings(${name})
  gtest_discover_tests(${name}
    TEST_PREFIX "${name}."
    PROPERTIES LABELS ${ARG_LABEL}
    DISCOVERY_MODE PRE_TEST
    DISCOVERY_TIMEOUT 60)
endfunction()

# kvp_bench(NAME SOURCES ... LIBS ...): a benchmark program (built only with
# KVP_BENCH=ON, never run by ctest).
function(kvp_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    KVP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    KVP_SHARED_DIR="${KVP_SHARED_DIR}")
  kvp_warnings(${name})
endfunction()
