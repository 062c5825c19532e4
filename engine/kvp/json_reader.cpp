#include "kvp/json_reader.h"

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"
#include "kvp/scene.h"

namespace kvp {

using nlohmann::json;

std::string SceneJsonReader::planningName(const json& j, const std::string& path) const {
  std::string s = string(j, path);
  if (!isPlanningName(s)) fail(path, "'" + s + "' is not a usable name (a letter or '_', then letters, digits or '_')");
  return s;
}

double SceneJsonReader::coordinate(const json& j, const std::string& path) const {
  const double v = number(j, path);
  if (std::abs(v) > Scene::kMaxCoordinate) {
    fail(path, showNumber(v) + " is beyond the scene's bound (|value| <= " + showNumber(Scene::kMaxCoordinate) +
                   " m, Scene::kMaxCoordinate)");
  }
  return v;
}

double SceneJsonReader::length(const json& j, const std::string& path) const {
  positive(j, path);
  return coordinate(j, path);
}

double SceneJsonReader::distance(const json& j, const std::string& path) const {
  nonNegative(j, path);
  return coordinate(j, path);
}

geometry::Vec3 SceneJsonReader::vec3(const json& j, const std::string& path) const {
  auto v = numbers(j, 3, path);
  for (std::size_t i = 0; i < 3; ++i) coordinate(j[i], jsonPath(path, i));
  return geometry::Vec3(v[0], v[1], v[2]);
}

geometry::Pose SceneJsonReader::pose(const json& j, const std::string& path) const {
  object(j, path);
  checkFields(j, path, {"position", "orientation"});
  geometry::Pose p = geometry::Pose::Identity();
  p.translation() = vec3(require(j, "position", path), jsonPath(path, "position"));
  if (const json* o = optional(j, "orientation")) {
    std::string op = jsonPath(path, "orientation");
    auto q = numbers(*o, 4, op);
    double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (std::abs(norm - 1.0) > Scene::kQuaternionTolerance) {
      fail(op, "quaternion " + showJson(*o) + " [qx, qy, qz, qw] has norm " + showNumber(norm) +
                   ", expected 1 (within " + showNumber(Scene::kQuaternionTolerance) + ")");
    }
    p.linear() = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
  }
  return p;
}

std::map<std::string, bool> SceneJsonReader::attributes(const json& j, const std::string& path) const {
  object(j, path);
  std::map<std::string, bool> out;
  for (auto it = j.begin(); it != j.end(); ++it) {
    std::string p = jsonPath(path, it.key());
    if (!isPlanningName(it.key())) fail(p, "'" + it.key() + "' is not a usable predicate name");
    out[it.key()] = boolean(it.value(), p);
  }
  return out;
}

}  // namespace kvp
