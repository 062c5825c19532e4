# Benchmarks: programs that print tables; built with -DKVP_BENCH=ON (preset
# "bench"), never run by ctest. Each subfolder holds one family; see README.md.
find_package(benchmark REQUIRED)
file(GLOB bench_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${bench_dirs})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
