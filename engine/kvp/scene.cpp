#include "kvp/scene.h"

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "core/ros2_name.h"
#include "kinematics/chain.h"
#include "kinematics/forward.h"
#include "kvp/json_reader.h"

namespace kvp {

namespace fs = std::filesystem;
using nlohmann::json;

bool isPlanningName(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  for (char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  }
  return true;
}

// Reads one scene document, tracking the JSON path of every value it looks at
// (the JSON reading kit: kvp/json_reader.h).
class SceneReader : private SceneJsonReader {
 public:
  SceneReader(std::string file, fs::path base_dir, SceneOptions options)
      : SceneJsonReader(std::move(file), "(document)"), base_dir_(std::move(base_dir)), options_(options) {}

  Scene read(const json& root) {
    Scene s;
    s.file_ = file();
    object(root, "");
    checkFields(root, "",
                {"$schema", "name", "robots", "object_types", "obstacles", "locations", "objects", "sensors"});
    s.name_ = planningName(require(root, "name", ""), "name");
    forEach(root, "robots", "", [&](const json& j, const std::string& p) { s.robots_.push_back(robot(j, p)); });
    forEach(root, "object_types", "",
            [&](const json& j, const std::string& p) { s.object_types_.push_back(objectType(j, p)); });
    forEach(root, "obstacles", "",
            [&](const json& j, const std::string& p) { s.obstacles_.push_back(obstacle(j, p)); });
    forEach(root, "locations", "",
            [&](const json& j, const std::string& p) { s.locations_.push_back(location(j, p)); });
    forEach(root, "objects", "",
            [&](const json& j, const std::string& p) { s.objects_.push_back(sceneObject(s, j, p)); });
    forEach(root, "sensors", "", [&](const json& j, const std::string& p) { s.sensors_.push_back(sensor(j, p)); });
    checkNames(s);
    checkOccupancy(s);
    return s;
  }

 private:
  Vec3 unitVector(const json& j, const std::string& path) const {
    Vec3 v = vec3(j, path);
    if (v.norm() < 1e-9) fail(path, "expected a non-zero direction, got " + showJson(j));
    return v.normalized();
  }

  // A path written in the scene file, resolved against its folder; the file
  // (or directory) must exist.
  std::string resolve(const std::string& written, const std::string& path, bool directory = false) const {
    fs::path p(written);
    if (p.is_relative()) p = base_dir_ / p;
    p = p.lexically_normal();
    std::error_code ec;
    bool ok = directory ? fs::is_directory(p, ec) : fs::is_regular_file(p, ec);
    if (!ok) {
      fail(path, std::string("no such ") + (directory ? "directory" : "file") + " '" + written + "' (looked for " +
                     p.string() + ", relative to the scene file's folder)");
    }
    return p.string();
  }

  Shape shape(const json& j, const std::string& path) const {
    object(j, path);
    checkFields(j, path, {"mesh", "scale", "box", "cylinder", "sphere", "origin"});
    Shape s;
    int kinds = 0;
    for (const char* k : {"mesh", "box", "cylinder", "sphere"}) kinds += j.contains(k) ? 1 : 0;
    if (kinds != 1) {
      fail(path, "expected exactly one of 'mesh', 'box', 'cylinder', 'sphere', got " + std::to_string(kinds) + ": " +
                     showJson(j));
    }
    if (j.contains("scale") && !j.contains("mesh")) fail(jsonPath(path, "scale"), "'scale' applies to meshes only");
    if (const json* m = optional(j, "mesh")) {
      s.kind = Shape::Kind::kMesh;
      s.mesh_as_written = string(*m, jsonPath(path, "mesh"));
      s.mesh = resolve(s.mesh_as_written, jsonPath(path, "mesh"));
      if (const json* sc = optional(j, "scale")) {
        s.scale = vec3(*sc, jsonPath(path, "scale"));
        for (int i = 0; i < 3; ++i) {
          if (!(s.scale[i] > 0))
            fail(jsonPath(jsonPath(path, "scale"), i), "expected a positive scale, got " + showNumber(s.scale[i]));
        }
      }
    } else if (const json* b = optional(j, "box")) {
      s.kind = Shape::Kind::kBox;
      s.size = vec3(*b, jsonPath(path, "box"));
      for (int i = 0; i < 3; ++i) {
        if (!(s.size[i] > 0))
          fail(jsonPath(jsonPath(path, "box"), i), "expected a positive edge length, got " + showNumber(s.size[i]));
      }
    } else if (const json* c = optional(j, "cylinder")) {
      std::string cp = jsonPath(path, "cylinder");
      s.kind = Shape::Kind::kCylinder;
      object(*c, cp);
      checkFields(*c, cp, {"radius", "length"});
      s.radius = length(require(*c, "radius", cp), jsonPath(cp, "radius"));
      s.length = length(require(*c, "length", cp), jsonPath(cp, "length"));
    } else {
      s.kind = Shape::Kind::kSphere;
      s.radius = length(j["sphere"], jsonPath(path, "sphere"));
    }
    if (const json* o = optional(j, "origin")) s.origin = pose(*o, jsonPath(path, "origin"));
    return s;
  }
  std::vector<Shape> shapes(const json& parent, const std::string& path) const {
    std::vector<Shape> out;
    const json& a = require(parent, "shapes", path);
    std::string p = jsonPath(path, "shapes");
    if (!a.is_array() || a.empty()) fail(p, "expected a non-empty array of shapes, got " + showJson(a));
    for (std::size_t i = 0; i < a.size(); ++i) out.push_back(shape(a[i], jsonPath(p, i)));
    return out;
  }

  Gripper gripper(const json& j, const std::string& path) const {
    object(j, path);
    checkFields(j, path, {"max_opening", "finger_length", "approach_axis", "closing_axis"});
    Gripper g;
    g.max_opening = length(require(j, "max_opening", path), jsonPath(path, "max_opening"));
    g.finger_length = distance(require(j, "finger_length", path), jsonPath(path, "finger_length"));
    if (const json* a = optional(j, "approach_axis")) g.approach_axis = unitVector(*a, jsonPath(path, "approach_axis"));
    if (const json* c = optional(j, "closing_axis")) g.closing_axis = unitVector(*c, jsonPath(path, "closing_axis"));
    if (std::abs(g.approach_axis.dot(g.closing_axis)) > 1e-6) {
      fail(jsonPath(path, "closing_axis"), "the closing axis must be orthogonal to the approach axis (dot product " +
                                               showNumber(g.approach_axis.dot(g.closing_axis)) + ")");
    }
    return g;
  }

  RobotDecl robot(const json& j, const std::string& path) const {
    object(j, path);
    checkFields(j, path, {"name", "urdf", "package_paths", "base_pose", "home", "manipulators", "ros2"});
    RobotDecl r;
    r.path = path;
    r.name = planningName(require(j, "name", path), jsonPath(path, "name"));
    r.urdf_as_written = requiredString(j, "urdf", path);
    r.urdf = resolve(r.urdf_as_written, jsonPath(path, "urdf"));
    forEach(j, "package_paths", path, [&](const json& e, const std::string& p) {
      r.package_paths.push_back(resolve(string(e, p), p, /*directory=*/true));
    });
    r.base_pose = pose(require(j, "base_pose", path), jsonPath(path, "base_pose"));
    if (const json* h = optional(j, "home")) {
      std::string hp = jsonPath(path, "home");
      object(*h, hp);
      for (auto it = h->begin(); it != h->end(); ++it) r.home[it.key()] = number(it.value(), jsonPath(hp, it.key()));
    }
    const json& ms = require(j, "manipulators", path);
    std::string mp = jsonPath(path, "manipulators");
    if (!ms.is_array() || ms.empty()) fail(mp, "expected a non-empty array of manipulators, got " + showJson(ms));
    for (std::size_t i = 0; i < ms.size(); ++i) {
      const json& m = ms[i];
      std::string p = jsonPath(mp, i);
      object(m, p);
      checkFields(m, p, {"name", "base_link", "tool_link", "tool_offset", "gripper"});
      ManipulatorDecl d;
      d.path = p;
      d.name = planningName(require(m, "name", p), jsonPath(p, "name"));
      d.base_link = requiredString(m, "base_link", p);
      d.tool_link = requiredString(m, "tool_link", p);
      if (const json* t = optional(m, "tool_offset")) d.tool_offset = pose(*t, jsonPath(p, "tool_offset"));
      d.gripper = gripper(require(m, "gripper", p), jsonPath(p, "gripper"));
      r.manipulators.push_back(std::move(d));
    }
    r.ros2 = ros2(optional(j, "ros2"), jsonPath(path, "ros2"), r.name);
    if (options_.load_robots) loadRobot(r);
    return r;
  }

  // A ROS 2 name at `path`: valid, and absolute if `absolute`.
  std::string ros2Name(const json& j, const std::string& path, bool absolute) const {
    std::string name = string(j, path);
    if (std::optional<std::string> problem = ros2NameProblem(name, absolute))
      fail(path, "'" + name + "' is not a ROS 2 name: " + *problem);
    return name;
  }

  Ros2Names ros2(const json* j, const std::string& path, const std::string& robot) const {
    Ros2Names n;
    n.ns = "/" + robot;
    std::string joint_states = "joint_states", controller = "joint_trajectory_controller";
    std::string gripper_action = "gripper_controller/gripper_cmd", gripper_topic;
    if (j) {
      object(*j, path);
      checkFields(*j, path, {"namespace", "joint_states", "trajectory_controller", "gripper"});
      n.written = true;
      if (const json* v = optional(*j, "namespace")) n.ns = ros2Name(*v, jsonPath(path, "namespace"), true);
      if (const json* v = optional(*j, "joint_states"))
        joint_states = ros2Name(*v, jsonPath(path, "joint_states"), false);
      if (const json* v = optional(*j, "trajectory_controller"))
        controller = ros2Name(*v, jsonPath(path, "trajectory_controller"), false);
      if (const json* g = optional(*j, "gripper")) {
        const std::string gp = jsonPath(path, "gripper");
        object(*g, gp);
        checkFields(*g, gp, {"action", "topic", "open", "closed", "max_effort"});
        const json* action = optional(*g, "action");
        const json* topic = optional(*g, "topic");
        if (action && topic) fail(gp, "name an action or a topic for the gripper, not both");
        if (topic) {
          gripper_topic = ros2Name(*topic, jsonPath(gp, "topic"), false);
          gripper_action.clear();
        }
        if (action) gripper_action = ros2Name(*action, jsonPath(gp, "action"), false);
        if (const json* v = optional(*g, "open")) n.gripper_open = number(*v, jsonPath(gp, "open"));
        if (const json* v = optional(*g, "closed")) n.gripper_closed = number(*v, jsonPath(gp, "closed"));
        if (const json* v = optional(*g, "max_effort")) n.gripper_max_effort = number(*v, jsonPath(gp, "max_effort"));
        if (!(n.gripper_max_effort >= 0.0))
          fail(jsonPath(gp, "max_effort"), "expected a number >= 0, got " + showNumber(n.gripper_max_effort));
      }
    } else if (ros2NameProblem(n.ns, true)) {
      return n;  // a robot name ROS 2 cannot take: it must be named in "ros2" to be reached there
    }
    n.joint_states = ros2Resolve(n.ns, joint_states);
    n.trajectory_controller = ros2Resolve(n.ns, controller);
    if (!gripper_action.empty()) n.gripper_action = ros2Resolve(n.ns, gripper_action);
    if (!gripper_topic.empty()) n.gripper_topic = ros2Resolve(n.ns, gripper_topic);
    return n;
  }

  // Parses the URDF (kinematics only) and checks the links and the home
  // configuration the scene names against it.
  void loadRobot(RobotDecl& r) const {
    kinematics::UrdfOptions uo;
    uo.package_paths = r.package_paths;
    uo.file_roots = options_.file_roots;
    std::shared_ptr<const kinematics::RobotModel> model;
    try {
      model = std::make_shared<const kinematics::RobotModel>(kinematics::RobotModel::fromUrdfFile(r.urdf, uo));
    } catch (const Error& e) {
      fail(jsonPath(r.path, "urdf"), "cannot load '" + r.urdf_as_written + "': " + std::string(e.what()));
    }
    for (const auto& m : r.manipulators) {
      for (const auto& [key, link] : {std::pair<const char*, const std::string&>{"base_link", m.base_link},
                                      std::pair<const char*, const std::string&>{"tool_link", m.tool_link}}) {
        if (model->linkIndex(link) < 0) {
          fail(jsonPath(m.path, key),
               "no link '" + link + "' in " + r.urdf_as_written + " (robot '" + model->name() + "')");
        }
      }
      int dof = 0;
      try {
        dof = kinematics::Chain(*model, m.base_link, m.tool_link, m.tool_offset).dof();
      } catch (const Error& e) {
        fail(m.path, "'" + m.base_link + "' to '" + m.tool_link + "' is not a chain: " + e.message());
      }
      if (dof == 0)
        fail(jsonPath(m.path, "tool_link"), "no moving joint between '" + m.base_link + "' and '" + m.tool_link + "'");
    }
    Eigen::VectorXd q = model->neutralConfiguration();
    for (const auto& [joint, value] : r.home) {
      std::string p = jsonPath(jsonPath(r.path, "home"), joint);
      int ji = model->jointIndex(joint);
      if (ji < 0) fail(p, "no joint '" + joint + "' in " + r.urdf_as_written);
      int var = model->joint(ji).variable;
      if (var < 0) fail(p, "joint '" + joint + "' is not actuated (fixed or mimic)");
      const auto& lim = model->joint(ji).limits;
      if (value < lim.lower - 1e-9 || value > lim.upper + 1e-9) {
        fail(p, "home value " + showNumber(value) + " is outside the joint's limits [" + showNumber(lim.lower) + ", " +
                    showNumber(lim.upper) + "]");
      }
      q[var] = value;
    }
    r.home_q = q;
    r.model = std::move(model);
  }

  ObjectType objectType(const json& j, const std::string& path) const {
    object(j, path);
    checkFields(j, path, {"name", "domain_type", "shapes", "grasp"});
    ObjectType t;
    t.path = path;
    t.name = planningName(require(j, "name", path), jsonPath(path, "name"));
    t.domain_type = t.name;
    if (const json* d = optional(j, "domain_type")) t.domain_type = planningName(*d, jsonPath(path, "domain_type"));
    t.shapes = shapes(j, path);
    if (const json* g = optional(j, "grasp")) {
      std::string gp = jsonPath(path, "grasp");
      object(*g, gp);
      checkFields(*g, gp, {"axis", "height", "standoff", "approach_distance", "retreat_distance"});
      if (const json* a = optional(*g, "axis")) t.grasp.axis = unitVector(*a, jsonPath(gp, "axis"));
      if (const json* h = optional(*g, "height")) t.grasp.height = coordinate(*h, jsonPath(gp, "height"));
      if (const json* s = optional(*g, "standoff")) t.grasp.standoff = distance(*s, jsonPath(gp, "standoff"));
      if (const json* a = optional(*g, "approach_distance")) {
        t.grasp.approach_distance = distance(*a, jsonPath(gp, "approach_distance"));
      }
      if (const json* r = optional(*g, "retreat_distance")) {
        t.grasp.retreat_distance = distance(*r, jsonPath(gp, "retreat_distance"));
      }
    }
    return t;
  }

  Obstacle obstacle(const json& j, const std::string& path) const {
    object(j, path);
    checkFields(j, path, {"name", "pose", "shapes"});
    Obstacle o;
    o.path = path;
    o.name = requiredString(j, "name", path);
    o.pose = pose(require(j, "pose", path), jsonPath(path, "pose"));
    o.shapes = shapes(j, path);
    return o;
  }

  NamedLocation location(const json& j, const std::string& path) const {
    object(j, path);
    checkFields(j, path, {"name", "pose", "rack"});
    NamedLocation l;
    l.path = path;
    l.name = planningName(require(j, "name", path), jsonPath(path, "name"));
    l.pose = pose(require(j, "pose", path), jsonPath(path, "pose"));
    if (const json* r = optional(j, "rack")) l.rack = boolean(*r, jsonPath(path, "rack"));
    return l;
  }

  SceneObject sceneObject(const Scene& s, const json& j, const std::string& path) const {
    object(j, path);
    checkFields(j, path, {"name", "type", "at", "pose", "attributes"});
    SceneObject o;
    o.path = path;
    o.name = planningName(require(j, "name", path), jsonPath(path, "name"));
    std::string type = requiredString(j, "type", path);
    o.type = s.findObjectType(type);
    if (o.type < 0)
      fail(jsonPath(path, "type"), "unknown object type '" + type + "'" + namesOf(s.object_types_, "object types"));
    const json* at = optional(j, "at");
    const json* ps = optional(j, "pose");
    if (!at && !ps) fail(path, "an object needs 'at' (a location), 'pose', or both");
    if (at) {
      std::string loc = string(*at, jsonPath(path, "at"));
      o.location = s.findLocation(loc);
      if (o.location < 0)
        fail(jsonPath(path, "at"), "unknown location '" + loc + "'" + namesOf(s.locations_, "locations"));
      o.pose = s.locations_[static_cast<std::size_t>(o.location)].pose;
    }
    if (ps) {
      Pose p = pose(*ps, jsonPath(path, "pose"));
      if (at) {
        double d = (p.translation() - o.pose.translation()).norm();
        if (d > Scene::kAtTolerance) {
          fail(jsonPath(path, "pose"), "position " + showJson((*ps)["position"]) + " is " + showNumber(d) +
                                           " m from location '" +
                                           s.locations_[static_cast<std::size_t>(o.location)].name + "' (at most " +
                                           showNumber(Scene::kAtTolerance) + ")");
        }
      } else {
        double best = Scene::kAtTolerance;
        for (std::size_t i = 0; i < s.locations_.size(); ++i) {
          double d = (p.translation() - s.locations_[i].pose.translation()).norm();
          if (d <= best) {
            best = d;
            o.location = static_cast<int>(i);
          }
        }
      }
      o.pose = p;
    }
    if (const json* a = optional(j, "attributes")) o.attributes = attributes(*a, jsonPath(path, "attributes"));
    return o;
  }

  Sensor sensor(const json& j, const std::string& path) const {
    object(j, path);
    checkFields(j, path, {"name", "pose", "fov", "range", "intrinsics"});
    Sensor c;
    c.path = path;
    c.name = requiredString(j, "name", path);
    c.pose = pose(require(j, "pose", path), jsonPath(path, "pose"));
    std::string fp = jsonPath(path, "fov");
    auto fov = numbers(require(j, "fov", path), 2, fp);
    for (std::size_t i = 0; i < 2; ++i) {
      if (!(fov[i] > 0 && fov[i] < M_PI))
        fail(jsonPath(fp, i), "field of view " + showNumber(fov[i]) + " rad is outside (0, pi)");
    }
    std::string rp = jsonPath(path, "range");
    auto range = numbers(require(j, "range", path), 2, rp);
    for (std::size_t i = 0; i < 2; ++i) coordinate(require(j, "range", path)[i], jsonPath(rp, i));
    if (range[0] < 0) fail(jsonPath(rp, 0), "near distance " + showNumber(range[0]) + " is negative");
    if (!(range[1] > range[0])) {
      fail(jsonPath(rp, 1),
           "far distance " + showNumber(range[1]) + " is not beyond the near distance " + showNumber(range[0]));
    }
    c.fov_x = fov[0];
    c.fov_y = fov[1];
    c.near = range[0];
    c.far = range[1];
    if (const json* i = optional(j, "intrinsics")) c.intrinsics = intrinsics(*i, jsonPath(path, "intrinsics"), c);
    return c;
  }

  // A camera's image: its size, focal lengths and principal point (pixels)
  // must give the sensor's field of view (within 0.02 rad), which is what
  // the planner's view cone uses.
  CameraIntrinsics intrinsics(const json& j, const std::string& path, const Sensor& sensor) const {
    object(j, path);
    checkFields(j, path, {"width", "height", "fx", "fy", "cx", "cy", "depth_scale"});
    CameraIntrinsics c;
    c.width = static_cast<int>(integer(require(j, "width", path), jsonPath(path, "width"), 1, 16384));
    c.height = static_cast<int>(integer(require(j, "height", path), jsonPath(path, "height"), 1, 16384));
    if (static_cast<long long>(c.width) * c.height > 16LL * 1024 * 1024)
      fail(jsonPath(path, "height"),
           std::to_string(c.width) + "x" + std::to_string(c.height) + " pixels are more than 16 Mpixel");
    c.fx = positive(require(j, "fx", path), jsonPath(path, "fx"));
    c.fy = positive(require(j, "fy", path), jsonPath(path, "fy"));
    c.cx = number(require(j, "cx", path), jsonPath(path, "cx"));
    c.cy = number(require(j, "cy", path), jsonPath(path, "cy"));
    if (const json* d = optional(j, "depth_scale")) {
      c.depth_scale = positive(*d, jsonPath(path, "depth_scale"));
      if (c.depth_scale > 1)
        fail(jsonPath(path, "depth_scale"), showNumber(c.depth_scale) + " m per depth unit is more than 1");
    }
    for (const char* k : {"cx", "cy"}) {
      const double v = std::string(k) == "cx" ? c.cx : c.cy;
      if (std::abs(v) > 1e6) fail(jsonPath(path, k), "principal point " + showNumber(v) + " is beyond 1e6 pixels");
    }
    const double fov_x = 2 * std::atan(0.5 * c.width / c.fx), fov_y = 2 * std::atan(0.5 * c.height / c.fy);
    if (std::abs(fov_x - sensor.fov_x) > 0.02)
      fail(jsonPath(path, "fx"), "width and fx give a field of view of " + showNumber(fov_x) + " rad, fov[0] says " +
                                     showNumber(sensor.fov_x));
    if (std::abs(fov_y - sensor.fov_y) > 0.02)
      fail(jsonPath(path, "fy"), "height and fy give a field of view of " + showNumber(fov_y) + " rad, fov[1] says " +
                                     showNumber(sensor.fov_y));
    return c;
  }

  template <class T>
  static std::string namesOf(const std::vector<T>& items, const char* what) {
    if (items.empty()) return std::string(" (the scene has no ") + what + ")";
    std::string out = std::string(" (") + what + ": ";
    for (std::size_t i = 0; i < items.size() && i < 12; ++i) out += (i ? ", " : "") + items[i].name;
    if (items.size() > 12) out += ", ...";
    return out + ")";
  }

  // Names are unique within each list; objects, locations and manipulators
  // become planning constants, so they share one namespace.
  void checkNames(const Scene& s) const {
    auto unique = [&](const auto& items, const char* field) {
      std::map<std::string, std::string> seen;
      for (const auto& it : items) {
        auto [pos, fresh] = seen.emplace(it.name, it.path);
        if (!fresh) fail(jsonPath(it.path, field), "duplicate name '" + it.name + "' (also " + pos->second + ")");
      }
    };
    unique(s.robots_, "name");
    unique(s.object_types_, "name");
    unique(s.obstacles_, "name");
    unique(s.sensors_, "name");
    std::map<std::string, std::string> constants;
    auto constant = [&](const std::string& name, const std::string& path) {
      auto [pos, fresh] = constants.emplace(name, path);
      if (!fresh) fail(jsonPath(path, "name"), "duplicate planning name '" + name + "' (also " + pos->second + ")");
    };
    for (const auto& r : s.robots_) {
      for (const auto& m : r.manipulators) constant(m.name, m.path);
    }
    for (const auto& l : s.locations_) constant(l.name, l.path);
    for (const auto& o : s.objects_) constant(o.name, o.path);
  }

  void checkOccupancy(const Scene& s) const {
    std::vector<int> first(s.locations_.size(), -1);
    for (std::size_t i = 0; i < s.objects_.size(); ++i) {
      int l = s.objects_[i].location;
      if (l < 0 || s.locations_[static_cast<std::size_t>(l)].rack) continue;
      int& f = first[static_cast<std::size_t>(l)];
      if (f >= 0) {
        fail(s.objects_[i].path, "'" + s.objects_[i].name + "' and '" + s.objects_[static_cast<std::size_t>(f)].name +
                                     "' both stand at location '" + s.locations_[static_cast<std::size_t>(l)].name +
                                     "' (only a rack holds several)");
      }
      f = static_cast<int>(i);
    }
  }

  fs::path base_dir_;
  SceneOptions options_;
};

Scene Scene::fromJson(const std::string& text, const std::string& file, const std::string& base_dir,
                      const SceneOptions& options) {
  json root = parseJson(text, file);
  SceneReader reader(file, fs::path(base_dir), options);
  return reader.read(root);
}

Scene Scene::fromFile(const std::string& path, const SceneOptions& options) {
  const std::string text = readInputFile(path, "scene");
  fs::path dir = fs::absolute(fs::path(path)).parent_path();
  return fromJson(text, path, dir.string(), options);
}

int Scene::findObject(const std::string& n) const {
  for (std::size_t i = 0; i < objects_.size(); ++i)
    if (objects_[i].name == n) return static_cast<int>(i);
  return -1;
}

int Scene::findLocation(const std::string& n) const {
  for (std::size_t i = 0; i < locations_.size(); ++i)
    if (locations_[i].name == n) return static_cast<int>(i);
  return -1;
}

int Scene::findObjectType(const std::string& n) const {
  for (std::size_t i = 0; i < object_types_.size(); ++i)
    if (object_types_[i].name == n) return static_cast<int>(i);
  return -1;
}

std::optional<std::pair<int, int>> Scene::findManipulator(const std::string& n) const {
  for (std::size_t r = 0; r < robots_.size(); ++r) {
    for (std::size_t m = 0; m < robots_[r].manipulators.size(); ++m) {
      if (robots_[r].manipulators[m].name == n) return std::pair<int, int>{static_cast<int>(r), static_cast<int>(m)};
    }
  }
  return std::nullopt;
}

Scene Scene::withObjectAt(const std::string& object, const std::string& location) const {
  int o = findObject(object);
  if (o < 0) throw NotFoundError("scene '" + name_ + "' has no object '" + object + "'");
  int l = findLocation(location);
  if (l < 0) throw NotFoundError("scene '" + name_ + "' has no location '" + location + "'");
  if (!locations_[static_cast<std::size_t>(l)].rack) {
    for (std::size_t i = 0; i < objects_.size(); ++i) {
      if (static_cast<int>(i) != o && objects_[i].location == l) {
        throw ValidationError("location '" + location + "' is taken by '" + objects_[i].name + "'",
                              Location{file_, 0, 0, objects_[i].path});
      }
    }
  }
  Scene next = *this;
  auto& obj = next.objects_[static_cast<std::size_t>(o)];
  obj.location = l;
  obj.pose = locations_[static_cast<std::size_t>(l)].pose;
  next.version_ = version_ + 1;
  return next;
}

namespace {
const kinematics::RobotModel& requireModel(const RobotDecl& r) {
  if (!r.model) {
    throw ValidationError("robot '" + r.name + "' has no model: load the scene with SceneOptions::load_robots",
                          Location{{}, 0, 0, r.path});
  }
  return *r.model;
}
}  // namespace

Pose manipulatorBasePose(const RobotDecl& r, const ManipulatorDecl& m) {
  const kinematics::RobotModel& model = requireModel(r);
  kinematics::RobotData data(model);
  kinematics::forwardKinematics(model, r.home_q, data);
  return r.base_pose * data.link_poses[static_cast<std::size_t>(model.findLink(m.base_link))];
}

kinematics::Manipulator makeManipulator(const RobotDecl& r, const ManipulatorDecl& m) {
  const kinematics::RobotModel& model = requireModel(r);
  kinematics::ManipulatorSpec spec{m.name, m.base_link, m.tool_link, m.tool_offset};
  return kinematics::Manipulator(model, spec, manipulatorBasePose(r, m));
}

kinematics::GraspOptions graspOptions(const ObjectType& type, const Gripper& gripper) {
  kinematics::GraspOptions g;
  g.height = type.grasp.height;
  g.standoff = type.grasp.standoff;
  g.approach_distance = type.grasp.approach_distance;
  g.retreat_distance = type.grasp.retreat_distance;
  g.approach_axis = gripper.approach_axis;
  g.closing_axis = gripper.closing_axis;
  return g;
}

Pose graspFrame(const Pose& object, const ObjectType& type) {
  Pose turn = Pose::Identity();
  turn.linear() = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), type.grasp.axis).toRotationMatrix();
  return object * turn;
}

}  // namespace kvp
