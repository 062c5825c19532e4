find_package(nlohmann_json REQUIRED)

kvp_module(kvp
  SOURCES version.cpp json_reader.cpp scene.cpp scene_problem.cpp scene_generate.cpp scene_edit.cpp timing_table.cpp
          session.cpp session_geometry.cpp geometer.cpp scene_externs.cpp motions.cpp
          arm_moves.cpp schedule.cpp arrange.cpp
  DEPS kvp_knowledge kvp_motion
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

# Where `kvp scene generate` finds the bartender models by default.
target_compile_definitions(kvp_kvp PRIVATE KVP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
