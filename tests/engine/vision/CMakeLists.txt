find_package(nlohmann_json REQUIRED)
# vision: the camera, configuration and frame files (their errors), and the
# detector scored on frames rendered from the bartender scene and generated
# bars (docs/vision.md gives the targets these tests hold).
kvp_test(vision_test
  SOURCES vision_files_test.cpp detect_test.cpp
  LIBS kvp_vision kvp_scene_camera nlohmann_json::nlohmann_json
  LABEL unit)

# kvp vision render | detect end to end, the camera schema, the CLI's errors.
add_test(NAME vision.cli
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_vision_cli.py $<TARGET_FILE:kvp_cli>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli)
set_tests_properties(vision.cli PROPERTIES LABELS unit ENVIRONMENT "KVP_CACHE=${CMAKE_CURRENT_BINARY_DIR}/cache")
