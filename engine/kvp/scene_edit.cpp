#include "kvp/scene_edit.h"

#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_reader.h"

namespace kvp {

using json = nlohmann::ordered_json;

namespace {

Location at(const Scene& scene, const std::string& path) { return Location{scene.file(), 0, 0, path}; }

// The location whose placement position is within kAtTolerance of `pose`
// (the nearest), or -1.
int locationOf(const Scene& scene, const Pose& pose) {
  int found = -1;
  double best = Scene::kAtTolerance;
  for (std::size_t i = 0; i < scene.locations().size(); ++i) {
    double d = (pose.translation() - scene.locations()[i].pose.translation()).norm();
    if (d <= best) {
      best = d;
      found = static_cast<int>(i);
    }
  }
  return found;
}

// Sets object.location / object.pose from `at` and `pose` as the scene
// reader does: `at` alone takes the location's pose; `pose` alone finds the
// location; both must agree within kAtTolerance.
void place(const Scene& scene, SceneObject& object, const std::optional<std::string>& at_name,
           const std::optional<Pose>& pose) {
  // Poses also come from detections and library callers, not only from
  // scene JSON (which SceneJsonReader::pose bounds the same way).
  if (pose) {
    if (!pose->matrix().allFinite()) throw ValidationError("the pose is not finite", at(scene, "pose"));
    for (int i = 0; i < 3; ++i) {
      if (std::abs(pose->translation()[i]) > Scene::kMaxCoordinate) {
        throw ValidationError(showNumber(pose->translation()[i]) + " is beyond the scene's bound (|value| <= " +
                                  showNumber(Scene::kMaxCoordinate) + " m, Scene::kMaxCoordinate)",
                              at(scene, "pose.position[" + std::to_string(i) + "]"));
      }
    }
  }
  if (at_name) {
    int l = scene.findLocation(*at_name);
    if (l < 0) throw ValidationError("unknown location '" + *at_name + "'", at(scene, "at"));
    object.location = l;
    object.pose = scene.locations()[static_cast<std::size_t>(l)].pose;
    if (pose) {
      double d = (pose->translation() - object.pose.translation()).norm();
      if (d > Scene::kAtTolerance) {
        throw ValidationError("the pose is " + std::to_string(d) + " m from location '" + *at_name + "' (at most " +
                                  std::to_string(Scene::kAtTolerance) + ")",
                              at(scene, "pose"));
      }
      object.pose = *pose;
    }
  } else if (pose) {
    object.pose = *pose;
    object.location = locationOf(scene, *pose);
  }
}

void checkAttributes(const Scene& scene, const std::map<std::string, bool>& attributes) {
  for (const auto& [name, value] : attributes) {
    (void)value;
    if (!isPlanningName(name)) {
      throw ValidationError("'" + name + "' is not a usable predicate name", at(scene, "attributes." + name));
    }
  }
}

// Only one object may stand at a non-rack location.
void checkOccupancy(const Scene& scene, const std::vector<SceneObject>& objects, std::size_t changed) {
  int l = objects[changed].location;
  if (l < 0 || scene.locations()[static_cast<std::size_t>(l)].rack) return;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (i != changed && objects[i].location == l) {
      throw Error(ErrorCode::kConflict,
                  "location '" + scene.locations()[static_cast<std::size_t>(l)].name + "' is taken by '" +
                      objects[i].name + "' (only a rack holds several)",
                  at(scene, "at"));
    }
  }
}

int requireObject(const Scene& scene, const std::string& name) {
  int o = scene.findObject(name);
  if (o < 0) throw NotFoundError("scene '" + scene.name() + "' has no object '" + name + "'");
  return o;
}

json vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

json poseJson(const Pose& p) {
  Eigen::Quaterniond q(p.linear());
  q.normalize();
  return json{{"position", vec(p.translation())}, {"orientation", json::array({q.x(), q.y(), q.z(), q.w()})}};
}

json shapeJson(const Shape& s) {
  json j;
  switch (s.kind) {
    case Shape::Kind::kMesh:
      j["mesh"] = s.mesh;
      j["scale"] = vec(s.scale);
      break;
    case Shape::Kind::kBox: j["box"] = vec(s.size); break;
    case Shape::Kind::kCylinder: j["cylinder"] = {{"radius", s.radius}, {"length", s.length}}; break;
    case Shape::Kind::kSphere: j["sphere"] = s.radius; break;
  }
  j["origin"] = poseJson(s.origin);
  return j;
}

json shapesJson(const std::vector<Shape>& shapes) {
  json a = json::array();
  for (const auto& s : shapes) a.push_back(shapeJson(s));
  return a;
}

json objectJson(const Scene& scene, const SceneObject& o) {
  json j{{"name", o.name}, {"type", scene.objectTypes()[static_cast<std::size_t>(o.type)].name}};
  if (o.location >= 0) j["at"] = scene.locations()[static_cast<std::size_t>(o.location)].name;
  j["pose"] = poseJson(o.pose);
  if (!o.attributes.empty()) {
    json a = json::object();
    for (const auto& [k, v] : o.attributes) a[k] = v;
    j["attributes"] = a;
  }
  return j;
}

}  // namespace

Scene SceneEditor::withObjects(const Scene& scene, std::vector<SceneObject> objects) {
  Scene next = scene;
  for (std::size_t i = 0; i < objects.size(); ++i) objects[i].path = "objects[" + std::to_string(i) + "]";
  next.objects_ = std::move(objects);
  next.version_ = scene.version_ + 1;
  return next;
}

Scene SceneEditor::withVersion(const Scene& scene, std::uint64_t version) {
  Scene next = scene;
  next.version_ = version;
  return next;
}

Scene withObject(const Scene& scene, const ObjectSpec& spec) {
  if (!isPlanningName(spec.name)) {
    throw ValidationError("'" + spec.name + "' is not a usable name (a letter or '_', then letters, digits or '_')",
                          at(scene, "name"));
  }
  bool taken = scene.findObject(spec.name) >= 0 || scene.findLocation(spec.name) >= 0 ||
               scene.findManipulator(spec.name).has_value();
  if (taken) throw Error(ErrorCode::kConflict, "the planning name '" + spec.name + "' is taken", at(scene, "name"));
  SceneObject o;
  o.name = spec.name;
  o.type = scene.findObjectType(spec.type);
  if (o.type < 0) throw ValidationError("unknown object type '" + spec.type + "'", at(scene, "type"));
  if (!spec.at && !spec.pose)
    throw ValidationError("an object needs 'at' (a location), 'pose', or both", at(scene, ""));
  place(scene, o, spec.at, spec.pose);
  checkAttributes(scene, spec.attributes);
  o.attributes = spec.attributes;
  std::vector<SceneObject> objects = scene.objects();
  objects.push_back(std::move(o));
  checkOccupancy(scene, objects, objects.size() - 1);
  return SceneEditor::withObjects(scene, std::move(objects));
}

Scene withoutObject(const Scene& scene, const std::string& name) {
  int o = requireObject(scene, name);
  std::vector<SceneObject> objects = scene.objects();
  objects.erase(objects.begin() + o);
  return SceneEditor::withObjects(scene, std::move(objects));
}

Scene withObjectPose(const Scene& scene, const std::string& name, const Pose& pose) {
  ObjectChange change;
  change.pose = pose;
  return withObjectChange(scene, name, change);
}

Scene withObjectChange(const Scene& scene, const std::string& name, const ObjectChange& change) {
  auto o = static_cast<std::size_t>(requireObject(scene, name));
  std::vector<SceneObject> objects = scene.objects();
  SceneObject& obj = objects[o];
  if (change.at || change.pose) place(scene, obj, change.at, change.pose);
  if (change.attributes) {
    checkAttributes(scene, *change.attributes);
    obj.attributes = *change.attributes;
  }
  checkOccupancy(scene, objects, o);
  return SceneEditor::withObjects(scene, std::move(objects));
}

nlohmann::ordered_json sceneToJson(const Scene& scene) {
  json root;
  root["name"] = scene.name();
  json robots = json::array();
  for (const auto& r : scene.robots()) {
    json jr{{"name", r.name}, {"urdf", r.urdf}, {"base_pose", poseJson(r.base_pose)}};
    if (!r.package_paths.empty()) jr["package_paths"] = r.package_paths;
    if (!r.home.empty()) {
      json h = json::object();
      for (const auto& [k, v] : r.home) h[k] = v;
      jr["home"] = h;
    }
    json ms = json::array();
    for (const auto& m : r.manipulators) {
      ms.push_back({{"name", m.name},
                    {"base_link", m.base_link},
                    {"tool_link", m.tool_link},
                    {"tool_offset", poseJson(m.tool_offset)},
                    {"gripper",
                     {{"max_opening", m.gripper.max_opening},
                      {"finger_length", m.gripper.finger_length},
                      {"approach_axis", vec(m.gripper.approach_axis)},
                      {"closing_axis", vec(m.gripper.closing_axis)}}}});
    }
    jr["manipulators"] = ms;
    if (r.ros2.written) {
      json gripper{
          {"open", r.ros2.gripper_open}, {"closed", r.ros2.gripper_closed}, {"max_effort", r.ros2.gripper_max_effort}};
      if (!r.ros2.gripper_topic.empty())
        gripper["topic"] = r.ros2.gripper_topic;
      else
        gripper["action"] = r.ros2.gripper_action;
      jr["ros2"] = {{"namespace", r.ros2.ns},
                    {"joint_states", r.ros2.joint_states},
                    {"trajectory_controller", r.ros2.trajectory_controller},
                    {"gripper", gripper}};
    }
    robots.push_back(jr);
  }
  root["robots"] = robots;
  json types = json::array();
  for (const auto& t : scene.objectTypes()) {
    types.push_back({{"name", t.name},
                     {"domain_type", t.domain_type},
                     {"shapes", shapesJson(t.shapes)},
                     {"grasp",
                      {{"axis", vec(t.grasp.axis)},
                       {"height", t.grasp.height},
                       {"standoff", t.grasp.standoff},
                       {"approach_distance", t.grasp.approach_distance},
                       {"retreat_distance", t.grasp.retreat_distance}}}});
  }
  root["object_types"] = types;
  json obstacles = json::array();
  for (const auto& o : scene.obstacles()) {
    obstacles.push_back({{"name", o.name}, {"pose", poseJson(o.pose)}, {"shapes", shapesJson(o.shapes)}});
  }
  root["obstacles"] = obstacles;
  json locations = json::array();
  for (const auto& l : scene.locations()) {
    locations.push_back({{"name", l.name}, {"pose", poseJson(l.pose)}, {"rack", l.rack}});
  }
  root["locations"] = locations;
  json objects = json::array();
  for (const auto& o : scene.objects()) objects.push_back(objectJson(scene, o));
  root["objects"] = objects;
  json sensors = json::array();
  for (const auto& s : scene.sensors()) {
    json sensor = {{"name", s.name},
                   {"pose", poseJson(s.pose)},
                   {"fov", json::array({s.fov_x, s.fov_y})},
                   {"range", json::array({s.near, s.far})}};
    if (const auto& i = s.intrinsics) {
      sensor["intrinsics"] = {
          {"width", i->width}, {"height", i->height},          {"fx", i->fx}, {"fy", i->fy}, {"cx", i->cx},
          {"cy", i->cy},       {"depth_scale", i->depth_scale}};
    }
    sensors.push_back(sensor);
  }
  root["sensors"] = sensors;
  return root;
}

nlohmann::ordered_json objectToJson(const Scene& scene, const SceneObject& object) { return objectJson(scene, object); }

}  // namespace kvp
