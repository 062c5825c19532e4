# The two DDS profiles of kvp-server side by side (bench_dds_profiles.cpp):
# state and command latencies against kvp-fake-robot.
kvp_bench(bench_dds_profiles SOURCES bench_dds_profiles.cpp LIBS kvp_dds_bridge kvp_ros2_scene)
target_compile_definitions(bench_dds_profiles PRIVATE KVP_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_dds_profiles kvp_fake_robot)
