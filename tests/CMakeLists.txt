find_package(GTest REQUIRED)
include(GoogleTest)
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# Unit tests mirror the engine tree: tests/engine/<module>/.
foreach(module core knowledge geometry collision kinematics motion kvp execution vision cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/engine/${module}/CMakeLists.txt)
    add_subdirectory(engine/${module})
  endif()
endforeach()

add_subdirectory(layering)

foreach(suite service e2e cluster deploy ui)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/CMakeLists.txt)
    add_subdirectory(${suite})
  endif()
endforeach()

if(KVP_BENCH)
  add_subdirectory(bench)
endif()
