#pragma once
// What the detector looks for (docs/vision.md, "The vision configuration").
// Every key has a default; a file need give only what it changes:
//   {"liquid_hsv_min": [5, 110, 50], "liquid_hsv_max": [32, 255, 255], "full_fraction": 0.35}
// or the same in YAML.
// Hues are OpenCV's (0..180), saturation and value 0..255. Lengths in metres.
#include <array>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>

namespace kvp::vision {

struct VisionConfig {
  // The liquid's colour range (inclusive, OpenCV HSV) and the fraction of a
  // bottle's pixels inside it from which the bottle is full.
  std::array<int, 3> liquid_hsv_min{5, 110, 50};
  std::array<int, 3> liquid_hsv_max{32, 255, 255};
  double full_fraction = 0.35;

  // The support surface: fitted to the depth (a plane through the highest
  // large horizontal patch) unless surface_z gives its height.
  std::optional<double> surface_z;
  double surface_tolerance = 0.012;  // a point this close to the plane is the surface
  // What stands lower than this above it is the surface (a tray or a rack's
  // 2 cm floor is; a bottle's foot is too, which costs nothing).
  double min_above = 0.025;

  // What counts as a bottle: its height, the radius of its widest part, and
  // a neck: the part within neck_band of its top is at most max_neck_ratio
  // as wide as its body (a box or a can is as wide at the top).
  double min_height = 0.15, max_height = 0.45;
  double min_radius = 0.02, max_radius = 0.07;
  double max_neck_ratio = 0.7;
  double neck_band = 0.04;
  int min_pixels = 30;  // fewer pixels: noise, not an object

  // Clustering: cells of the top view (m); points in touching cells are one object.
  double cell = 0.01;

  // Association with the scene's objects (kvp vision detect --scene, the
  // kvp-vision node): a detection within this distance (m, horizontal) of
  // an object's axis is that object.
  double match_tolerance = 0.06;
  // The object type new bottles get, and the fluent a sense request names:
  // "<empty_fluent>(object)" is true when the bottle is empty.
  std::string object_type = "bottle";
  std::string empty_fluent = "isEmptyBottle";

  // Reads a configuration file: YAML when its name ends in .yaml or .yml,
  // else JSON. @throws kvp::NotFoundError, kvp::ParseError,
  // kvp::ValidationError naming the key.
  static VisionConfig fromFile(const std::string& path);
  static VisionConfig fromJson(const std::string& text, const std::string& file);
  static VisionConfig fromDocument(const nlohmann::json& root, const std::string& file);
};

}  // namespace kvp::vision
