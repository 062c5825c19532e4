#include "vision/frame.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <utility>
#include <vector>

#include "core/error.h"

namespace kvp::vision {

namespace {

// Width and height from a PNG's IHDR or a JPEG's SOF marker, read before
// OpenCV decodes anything; nullopt for any other file.
std::optional<std::pair<long long, long long>> headerSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<unsigned char> head(64 * 1024);
  in.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  auto be = [&](std::size_t at, int bytes) {
    long long v = 0;
    for (int k = 0; k < bytes; ++k) v = (v << 8) | head[at + static_cast<std::size_t>(k)];
    return v;
  };
  static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (head.size() >= 24 && std::equal(png, png + 8, head.begin()) &&
      std::equal(head.begin() + 12, head.begin() + 16, reinterpret_cast<const unsigned char*>("IHDR")))
    return std::make_pair(be(16, 4), be(20, 4));
  if (head.size() >= 4 && head[0] == 0xFF && head[1] == 0xD8) {
    for (std::size_t at = 2; at + 9 < head.size();) {
      if (head[at] != 0xFF) return std::nullopt;
      const unsigned char marker = head[at + 1];
      if (marker == 0xFF) {
        ++at;
        continue;
      }
      const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) return std::make_pair(be(at + 7, 2), be(at + 5, 2));
      at += 2 + static_cast<std::size_t>(be(at + 2, 2));
    }
  }
  return std::nullopt;
}

cv::Mat readImage(const std::string& path, int flags, const char* what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw NotFoundError(std::string("no such ") + what + " image '" + path + "'");
  const auto bytes = std::filesystem::file_size(path, ec);
  if (ec || static_cast<long long>(bytes) > kMaxImageBytes)
    throw ValidationError(std::string(what) + " image '" + path + "': larger than " + std::to_string(kMaxImageBytes) +
                          " bytes");
  const auto size = headerSize(path);
  if (!size) throw ValidationError(std::string(what) + " image '" + path + "': not a PNG or JPEG file");
  if (size->first <= 0 || size->second <= 0 || size->first * size->second > kMaxImagePixels)
    throw ValidationError(std::string(what) + " image '" + path + "': " + std::to_string(size->first) + "x" +
                          std::to_string(size->second) + " pixels, more than " + std::to_string(kMaxImagePixels));
  cv::Mat image;
  try {
    image = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    throw ValidationError(std::string(what) + " image '" + path + "': cannot be decoded (" + e.msg + ")");
  }
  if (image.empty()) throw ValidationError(std::string(what) + " image '" + path + "': not a readable image");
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
