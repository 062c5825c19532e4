#include "kvp/scene_generate.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <vector>

#include "core/error.h"

namespace kvp {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kSpacing = 1.1;    // m between neighbouring arm bases
constexpr double kBarHeight = 0.9;  // m, the counter top
constexpr int kPlacesPerArm = 5;    // its own places: front left, right and far, back, back left

json pose(double x, double y, double z, const std::vector<double>& q = {0, 0, 0, 1}) {
  return {{"position", {x, y, z}}, {"orientation", q}};
}

json box(double sx, double sy, double sz, double x, double y, double z) {
  return {{"box", {sx, sy, sz}}, {"origin", pose(x, y, z)}};
}

}  // namespace

std::string defaultBartenderModels() { return std::string(KVP_SOURCE_DIR) + "/models/bartender"; }

std::string generateBartenderScene(const BartenderSceneOptions& o, const std::string& output_dir) {
  if (o.arms < 2) throw ValidationError("--arms must be 2 or more, got " + std::to_string(o.arms));
  const int places = kPlacesPerArm * o.arms + 3;
  if (o.bottles < 0 || o.bottles > places) {
    throw ValidationError("--bottles must be between 0 and " + std::to_string(places) + " for " +
                          std::to_string(o.arms) + " arms, got " + std::to_string(o.bottles));
  }
  if (o.known_full < 0 || o.known_full > o.bottles) {
    throw ValidationError("--known-full must be between 0 and the number of bottles, got " +
                          std::to_string(o.known_full));
  }
  fs::path models = fs::absolute(o.models_dir);
  if (!fs::exists(models / "arm.urdf")) {
    throw ValidationError("no arm.urdf in the models folder '" + models.string() + "' (--models)");
  }
  // Relative to where the scene is written; absolute when that is unknown.
  auto rel = [&](const std::string& file) {
    if (output_dir.empty()) return (models / file).lexically_normal().generic_string();
    return fs::relative(models / file, fs::absolute(output_dir)).generic_string();
  };

  json s;
  s["name"] = "bartender_" + std::to_string(o.bottles) + "x" + std::to_string(o.arms);
  const double x0 = -kSpacing * (o.arms - 1) / 2.0;
  auto baseX = [&](int i) { return x0 + kSpacing * i; };

  json robots = json::array();
  for (int i = 0; i < o.arms; ++i) {
    std::string n = std::to_string(i);
    robots.push_back({{"name", "arm" + n},
                      {"urdf", rel("arm.urdf")},
                      {"base_pose", pose(baseX(i), 0, kBarHeight)},
                      {"home",
                       {{"shoulder_pan", 0.0},
                        {"shoulder_lift", -1.5708},
                        {"elbow", 1.5708},
                        {"wrist_1", -1.5708},
                        {"wrist_2", -1.5708},
                        {"wrist_3", 0.0}}},
                      {"manipulators",
                       {{{"name", "robot" + n},
                         {"base_link", "base_link"},
                         {"tool_link", "tcp"},
                         {"gripper",
                          {{"max_opening", 0.09},
                           {"finger_length", 0.1},
                           {"approach_axis", {0, 0, 1}},
                           {"closing_axis", {0, 1, 0}}}}}}}});
  }
  s["robots"] = robots;
  s["object_types"] = {{{"name", "bottle"},
                        {"shapes", {{{"mesh", rel("meshes/bottle.obj")}}}},
                        {"grasp",
                         {{"axis", {0, 0, 1}},
                          {"height", 0.12},
                          {"standoff", 0.0},
                          {"approach_distance", 0.1},
                          {"retreat_distance", 0.1}}}}};

  const double rack_x = baseX(o.arms - 1) + 0.65, rack_y = -0.35;
  const double length = kSpacing * (o.arms - 1) + 3.0 - kSpacing;
  json obstacles = json::array();
  obstacles.push_back(
      {{"name", "counter"}, {"pose", pose(0, 0, kBarHeight / 2)}, {"shapes", {{{"box", {length, 1.0, kBarHeight}}}}}});
  obstacles.push_back(
      {{"name", "rack"},
       {"pose", pose(rack_x, rack_y, kBarHeight)},
       {"shapes",
        {box(0.3, 0.3, 0.02, 0, 0, 0.01), box(0.01, 0.3, 0.04, 0.145, 0, 0.04), box(0.01, 0.3, 0.04, -0.145, 0, 0.04),
         box(0.3, 0.01, 0.04, 0, 0.145, 0.04), box(0.3, 0.01, 0.04, 0, -0.145, 0.04)}}});
  s["obstacles"] = obstacles;

  // Places: each arm's own (bottles stand there), the hand-offs, the rack.
  json locations = json::array();
  std::vector<std::string> own;
  auto place = [&](const std::string& name, double x, double y) {
    locations.push_back({{"name", name}, {"pose", pose(x, y, kBarHeight)}});
  };
  for (int i = 0; i < o.arms; ++i) {
    std::string n = std::to_string(i);
    double x = baseX(i);
    if (i == 0) {
      place("end_left", x - 0.65, 0.35);
      place("end_left_back", x - 0.4, -0.35);
      own.push_back("end_left");
      own.push_back("end_left_back");
    }
    place("a" + n + "_front_left", x - 0.2, 0.45);
    place("a" + n + "_front_right", x + 0.2, 0.45);
    place("a" + n + "_back", x, -0.45);
    place("a" + n + "_front", x, 0.62);
    place("a" + n + "_back_left", x - 0.22, -0.5);
    for (const char* k : {"_front_left", "_front_right", "_back", "_front", "_back_left"}) {
      own.push_back("a" + n + k);
    }
    if (i + 1 < o.arms) place("handoff" + n, x + kSpacing / 2, 0.4);
    if (i + 1 == o.arms) own.push_back("end_right"), place("end_right", x + 0.65, 0.35);
  }
  locations.push_back({{"name", "dishwasher"}, {"pose", pose(rack_x, rack_y, kBarHeight + 0.02)}, {"rack", true}});
  s["locations"] = locations;

  std::mt19937_64 rng(o.seed);
  std::shuffle(own.begin(), own.end(), rng);
  own.resize(static_cast<std::size_t>(o.bottles));
  std::sort(own.begin(), own.end());
  json objects = json::array();
  for (int b = 0; b < o.bottles; ++b) {
    json obj = {{"name", "bottle" + std::to_string(b)}, {"type", "bottle"}, {"at", own[static_cast<std::size_t>(b)]}};
    if (b < o.known_full) obj["attributes"] = {{"isEmptyBottle", false}};
    objects.push_back(obj);
  }
  s["objects"] = objects;

  json sensors = json::array();
  for (int i = 0; i < o.arms; ++i) {
    // Above the arm, looking down (a half turn about x: +z of the camera is -z of the world).
    sensors.push_back({{"name", "camera" + std::to_string(i)},
                       {"pose", pose(baseX(i), 0.0, 2.4, {1, 0, 0, 0})},
                       {"fov", {1.6, 1.2}},
                       {"range", {0.3, 2.5}},
                       // 640 x 480 pixels with the field of view above (docs/vision.md).
                       {"intrinsics",
                        {{"width", 640},
                         {"height", 480},
                         {"fx", 310.79},
                         {"fy", 350.81},
                         {"cx", 319.5},
                         {"cy", 239.5},
                         {"depth_scale", 0.001}}}});
  }
  s["sensors"] = sensors;
  return s.dump(2) + "\n";
}

}  // namespace kvp
