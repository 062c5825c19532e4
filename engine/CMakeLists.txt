# One library target per module, kvp_<module>; the arrows of docs/design.md
# are the DEPS of each module and nothing else (tests/layering checks the
# #include lines against the same table).
foreach(module core knowledge geometry collision kinematics motion kvp execution vision)
  add_subdirectory(${module})
endforeach()
# The `kvp` command line, above every module.
add_subdirectory(cli)
