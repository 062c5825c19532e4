# libFuzzer targets (preset "fuzz": clang, ASan + UBSan; tests/fuzz/README.md).
# Never run by ctest: run.sh runs one for a given time on its seed corpus.
foreach(target kvp pddl pks scene http_body urdf dds)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_compile_definitions(fuzz_${target} PRIVATE KVP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_include_directories(fuzz_${target} PRIVATE ${PROJECT_SOURCE_DIR}/engine ${PROJECT_SOURCE_DIR})
endforeach()
target_link_libraries(fuzz_kvp PRIVATE kvp_knowledge)
target_link_libraries(fuzz_pddl PRIVATE kvp_knowledge)
target_link_libraries(fuzz_pks PRIVATE kvp_knowledge)
target_link_libraries(fuzz_scene PRIVATE kvp_kvp)
target_link_libraries(fuzz_http_body PRIVATE kvp_server_lib)
# fuzz_urdf reads meshes only under models/ and the shared models.
target_compile_definitions(fuzz_urdf PRIVATE KVP_SHARED_DIR="${KVP_SHARED_DIR}")
target_link_libraries(fuzz_urdf PRIVATE kvp_kinematics)
target_link_libraries(fuzz_dds PRIVATE kvp_dds_bridge kvp_kvp)
