find_package(nlohmann_json REQUIRED)
# vision: the camera, configuration and frame files (their errors), and the
# detector scored on frames rendered from the bartender scene and generated
# bars (docs/vision.md gives the targets these tests hold).
kvp_test(vision_test
  SOURCES vision_files_test.cpp detect_test.cpp
  LIBS kvp_vision kvp_scene_camera nlohmann_json::nlohmann_json
  LABEL unit)
