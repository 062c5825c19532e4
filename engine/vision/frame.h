#pragma once
// One RGB-D frame: a colour image and a depth image of the same size, taken
// by one Camera. On disk: the colour image a PNG or JPEG (8-bit), the depth a
// 16-bit single-channel PNG whose value times Camera::depth_scale is metres
// along the optical axis, 0 where the sensor had no reading.
#include <opencv2/core.hpp>
#include <string>

#include "vision/camera.h"

namespace kvp::vision {

struct Frame {
  cv::Mat rgb;    // CV_8UC3, in OpenCV's channel order (B, G, R)
  cv::Mat depth;  // CV_16UC1
};

// Largest number of pixels an image file may decode to (16 Mpixel, what
// Camera::kMaxPixels allows): a 16-byte PNG header may claim 2^31 x 2^31
// pixels. The size is read from the file's header before OpenCV decodes it.
constexpr long long kMaxImagePixels = 16LL * 1024 * 1024;
// Largest image file read (256 MB).
constexpr long long kMaxImageBytes = 256LL * 1024 * 1024;

// @throws kvp::NotFoundError (no file), kvp::ValidationError (not a PNG or
// JPEG, unreadable, not 16-bit single-channel depth, more than
// kMaxImagePixels or kMaxImageBytes), naming the file.
Frame readFrame(const std::string& rgb_path, const std::string& depth_path);
// @throws kvp::IoError naming the file it could not write.
void writeFrame(const Frame& frame, const std::string& rgb_path, const std::string& depth_path);
// A single-channel 8-bit image (a mask) as a PNG. @throws kvp::IoError.
void writeMask(const cv::Mat& mask, const std::string& path);

// Throws kvp::ValidationError unless the frame fits the camera: both images
// the camera's size, of the types above, and some depth reading in it.
void checkFrame(const Frame& frame, const Camera& camera);

}  // namespace kvp::vision
