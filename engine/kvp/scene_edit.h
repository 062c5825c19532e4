#pragma once
// Edits of a kvp::Scene: each returns a new snapshot with version() + 1 and
// leaves the original untouched (plans running on it keep seeing it). Used by
// kvp-server for PUT/PATCH/DELETE of scene objects; robots, object types,
// obstacles, locations and sensors are not edited here (a new scene document
// replaces them).
//
// Errors carry a Location whose path is relative to the edited object
// ("name", "type", "at", "pose", "attributes.<p>"), so a caller can prefix
// the path of the request it read the object from.

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "kvp/scene.h"

namespace kvp {

// An object as a scene file's "objects" entry describes it.
struct ObjectSpec {
  std::string name;                        // a planning name, unique among objects, locations, manipulators
  std::string type;                        // an object type of the scene
  std::optional<std::string> at;           // a named location
  std::optional<Pose> pose;                // world frame; at least one of at, pose
  std::map<std::string, bool> attributes;  // known unary predicates
};

// What PATCH may change on an existing object; unset fields stay.
struct ObjectChange {
  std::optional<std::string> at;
  std::optional<Pose> pose;
  std::optional<std::map<std::string, bool>> attributes;  // replaces all attributes
};

// Reaches the private parts of a Scene for the edits below (and only them).
class SceneEditor {
 public:
  // `scene` with its objects replaced and version() + 1; checks names and
  // occupancy of the new object list.
  static Scene withObjects(const Scene& scene, std::vector<SceneObject> objects);
  // `scene` with version() set to `version` (a replaced scene document
  // continues the version count of the scene it replaces).
  static Scene withVersion(const Scene& scene, std::uint64_t version);
};

// `scene` with one more object.
// @throws kvp::ValidationError (bad name, unknown type or location, pose far
//   from `at`, neither given), kvp::Error with kConflict (name taken,
//   location occupied).
Scene withObject(const Scene& scene, const ObjectSpec& spec);

// `scene` without object `name`. @throws kvp::NotFoundError.
Scene withoutObject(const Scene& scene, const std::string& name);

// `scene` with object `name` moved to `pose` (its location becomes the one
// within Scene::kAtTolerance of the pose, or none).
// @throws kvp::NotFoundError, kvp::Error with kConflict (location occupied).
Scene withObjectPose(const Scene& scene, const std::string& name, const Pose& pose);

// `scene` with `change` applied to object `name`. Same @throws as
// withObject, plus kvp::NotFoundError for an unknown object.
Scene withObjectChange(const Scene& scene, const std::string& name, const ObjectChange& change);

// The scene as a scene document (api/schemas/scene.schema.json) with every
// file path absolute, so that Scene::fromJson reads it back from any folder.
nlohmann::ordered_json sceneToJson(const Scene& scene);

// One object as its "objects" entry.
nlohmann::ordered_json objectToJson(const Scene& scene, const SceneObject& object);

}  // namespace kvp
