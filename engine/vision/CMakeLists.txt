# OpenCV does the image work: decoding and encoding (imgcodecs), median
# filtering, morphology, connected components, colour spaces (imgproc).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json REQUIRED)
find_package(yaml-cpp REQUIRED)

kvp_module(vision
  SOURCES camera.cpp config.cpp frame.cpp detect.cpp render.cpp
  DEPS kvp_geometry nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs
  PRIVATE_DEPS yaml-cpp)
