#pragma once
// Bottles in one RGB-D frame (docs/vision.md, "How detection works"):
//  1. depth to world points (the camera's pose);
//  2. the support surface: a plane fitted to the highest large horizontal
//     patch of points, or VisionConfig::surface_z;
//  3. what stands above it, clustered in a top view (cells of
//     VisionConfig::cell: points in touching cells are one object);
//  4. per cluster its height, the radius of its widest part and of its top:
//     a bottle is tall enough, round enough and has a neck; everything
//     else is reported as clutter;
//  5. a bottle's axis: the centre of its top (the cap is a disc around the
//     axis and seen whole from above), else of its widest part measured from
//     the side that faces the camera (the far side is hidden); its position
//     is that axis on the surface (x, y of the axis, z of the surface);
//  6. its content: the fraction of its pixels inside the liquid's colour
//     range: full from VisionConfig::full_fraction.
#include <string>
#include <utility>
#include <vector>

#include "vision/camera.h"
#include "vision/config.h"
#include "vision/frame.h"

namespace kvp::vision {

struct Detection {
  Vec3 position = Vec3::Zero();  // the axis on the surface (world frame, m)
  bool full = false;
  double liquid_fraction = 0;     // of its pixels
  double confidence = 0;          // of the content, 0.5 (at the threshold) .. 1
  double height = 0, radius = 0;  // m
  int pixels = 0;
  // Touches the image's border or lost its top to something in front:
  // partly seen, its position less certain.
  bool partial = false;
  std::string object;  // the scene object it was matched to (associate), or ""
  std::string content() const { return full ? "full" : "empty"; }
};

// Something standing on the surface that is not a bottle.
struct Clutter {
  Vec3 position = Vec3::Zero();
  double height = 0, radius = 0;
  int pixels = 0;
  std::string why;  // "too short (0.08 m)", "no neck", ...
};

struct DetectResult {
  std::vector<Detection> detections;
  std::vector<Clutter> clutter;
  double surface_z = 0;                                // the plane's height under the camera (m)
  int depth_pixels = 0;                                // pixels with a depth reading
  std::vector<std::pair<std::string, double>> stages;  // (stage, ms), in order
  // The masks it used (CV_8UC1, the camera's size): pixels above the
  // surface, of bottles, inside the liquid's colour range.
  cv::Mat above_mask, bottle_mask, liquid_mask;
};

// @throws kvp::ValidationError for a frame that does not fit the camera
// (checkFrame) or whose depth shows no surface.
DetectResult detect(const Frame& frame, const Camera& camera, const VisionConfig& config);

// A scene object a detection may be (its axis position, world frame).
struct KnownObject {
  std::string name;
  Vec3 position = Vec3::Zero();
};
// Sets Detection::object: pairs nearest first (horizontal distance within
// config.match_tolerance), each object and each detection at most once.
void associate(std::vector<Detection>& detections, const std::vector<KnownObject>& objects, const VisionConfig& config);

}  // namespace kvp::vision
