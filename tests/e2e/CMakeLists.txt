# End-to-end tests over DDS (label e2e). Each test uses its own DDS domain id
# so that the suite can run in parallel.
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../fakes ${CMAKE_CURRENT_BINARY_DIR}/../fakes)

# The DDS loopback tests need the fakes built first.
kvp_test(dds_e2e_test
  SOURCES dds_e2e_test.cpp dds_ports.cpp
  LIBS kvp_dds kvp_execution
  LABEL e2e)
add_dependencies(dds_e2e_test kvp_fake_robot kvp_fake_vision)
