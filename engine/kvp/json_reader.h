#pragma once
// The JSON reading kit (core/json_reader.h) with what scenes add: planning
// names, vectors, poses and object attributes. Scene files (kvp/scene.cpp)
// and kvp-server's request bodies read with it.

#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "core/json_reader.h"
#include "geometry/convex.h"

namespace kvp {

class SceneJsonReader : public JsonReader {
 public:
  using JsonReader::JsonReader;

  // A string usable as a planning name (kvp::isPlanningName, scene.h).
  std::string planningName(const nlohmann::json& j, const std::string& path) const;
  // A number with |v| <= Scene::kMaxCoordinate (metres, or a scale factor).
  double coordinate(const nlohmann::json& j, const std::string& path) const;
  // A length > 0, a distance >= 0, both <= Scene::kMaxCoordinate (metres).
  double length(const nlohmann::json& j, const std::string& path) const;
  double distance(const nlohmann::json& j, const std::string& path) const;
  // Three coordinate()s.
  geometry::Vec3 vec3(const nlohmann::json& j, const std::string& path) const;
  // {"position": [x, y, z], "orientation": [qx, qy, qz, qw]} (metres, each
  // coordinate within Scene::kMaxCoordinate; the orientation defaults to the
  // identity and must be a unit quaternion, within
  // Scene::kQuaternionTolerance).
  geometry::Pose pose(const nlohmann::json& j, const std::string& path) const;
  // {"<predicate>": true|false, ...}: planning names to booleans.
  std::map<std::string, bool> attributes(const nlohmann::json& j, const std::string& path) const;
};

}  // namespace kvp
