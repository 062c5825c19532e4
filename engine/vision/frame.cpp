#include "vision/frame.h"

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"

namespace kvp::vision {

namespace {

// OpenCV reads its decoding limit from the environment once, at the first
// decode: set it (unless the user did) before that.
void boundDecoding() {
  static const bool once = [] {
    ::setenv("OPENCV_IO_MAX_IMAGE_PIXELS", std::to_string(kMaxImagePixels).c_str(), 0);
    return true;
  }();
  (void)once;
}

cv::Mat readImage(const std::string& path, int flags, const char* what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw NotFoundError(std::string("no such ") + what + " image '" + path + "'");
  boundDecoding();
  cv::Mat image;
  try {
    image = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    throw ValidationError(std::string(what) + " image '" + path + "': cannot be decoded (" + e.msg + ")");
  }
  if (image.empty())
    throw ValidationError(std::string(what) + " image '" + path + "': not a readable image (PNG or JPEG expected)" +
                          " or larger than " + std::to_string(kMaxImagePixels) + " pixels");
  return image;
}

void writeImage(const cv::Mat& image, const std::string& path) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    throw IoError("cannot write image '" + path + "': " + e.msg);
  }
  if (!ok) throw IoError("cannot write image '" + path + "'");
}

}  // namespace

Frame readFrame(const std::string& rgb_path, const std::string& depth_path) {
  Frame f;
  f.rgb = readImage(rgb_path, cv::IMREAD_COLOR, "colour");
  f.depth = readImage(depth_path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE, "depth");
  if (f.depth.type() != CV_16UC1)
    throw ValidationError("depth image '" + depth_path + "': expected a 16-bit single-channel PNG, got " +
                          std::to_string(f.depth.elemSize1() * 8) + "-bit values");
  return f;
}

void writeFrame(const Frame& frame, const std::string& rgb_path, const std::string& depth_path) {
  writeImage(frame.rgb, rgb_path);
  writeImage(frame.depth, depth_path);
}

void writeMask(const cv::Mat& mask, const std::string& path) { writeImage(mask, path); }

void checkFrame(const Frame& frame, const Camera& camera) {
  auto size = [](const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); };
  const std::string want = std::to_string(camera.width) + "x" + std::to_string(camera.height);
  if (frame.rgb.type() != CV_8UC3) throw ValidationError("the colour image is not 8-bit with 3 channels");
  if (frame.depth.type() != CV_16UC1) throw ValidationError("the depth image is not 16-bit with 1 channel");
  if (frame.rgb.cols != camera.width || frame.rgb.rows != camera.height)
    throw ValidationError("the colour image is " + size(frame.rgb) + " pixels, the camera's are " + want);
  if (frame.depth.cols != camera.width || frame.depth.rows != camera.height)
    throw ValidationError("the depth image is " + size(frame.depth) + " pixels, the camera's are " + want);
  if (cv::countNonZero(frame.depth) == 0) throw ValidationError("the depth image holds no reading (every pixel is 0)");
}

}  // namespace kvp::vision
