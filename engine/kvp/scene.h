#pragma once
// kvp::Scene: the world a plan is made in, read from a scene file (JSON,
// api/schemas/scene.schema.json, docs/scenes.md): robots and their
// manipulators, object types, static obstacles, objects, named locations and
// sensors. A Scene is an immutable value: plans hold the snapshot they were
// made in, and a changed world is a new Scene with a higher version().
//
// Units: metres, radians; every pose maps the thing's own frame into the
// world frame (robot base poses, obstacles, objects, locations, sensors) or,
// for a manipulator's tool offset, the tool frame into its tool link frame.
//
// Loading validates everything it can without geometry: the JSON shape
// (unknown fields are errors), numbers, unit quaternions, names (unique, and
// usable as planning constants), references between entries, files (URDFs and
// meshes resolved relative to the scene file's folder, and present) and, with
// SceneOptions::load_robots, the URDFs themselves (links, joints, home
// configurations within limits). Every mistake is a kvp::ValidationError
// whose Location is {file, 0, 0, "<json path>"} (e.g. "objects[3].pose") and
// whose message names the offending value; malformed JSON is a
// kvp::ParseError with line and column. Meshes are not read here: the extern
// library decomposes them (engine/geometry, with its volume cache).

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "geometry/convex.h"
#include "kinematics/chain.h"
#include "kinematics/grasp.h"
#include "kinematics/robot_model.h"

namespace kvp {

using geometry::Pose;
using geometry::Vec3;

// A mesh or a primitive, centred at the origin of its own frame (URDF
// conventions: a cylinder's axis is z), posed by `origin` in its owner's frame.
struct Shape {
  enum class Kind { kMesh, kBox, kCylinder, kSphere };
  Kind kind = Kind::kBox;
  std::string mesh;             // kMesh: absolute path, resolved against the scene file's folder
  std::string mesh_as_written;  // kMesh: as written in the scene file
  Vec3 scale = Vec3::Ones();    // kMesh
  Vec3 size = Vec3::Zero();     // kBox: edge lengths
  double radius = 0.0;          // kCylinder, kSphere
  double length = 0.0;          // kCylinder
  Pose origin = Pose::Identity();
};

// How a gripper closes on an object, in the tool frame (see
// kinematics::GraspOptions): the approach axis points from the gripper to
// the object, the closing axis is the fingers' direction of motion.
struct Gripper {
  double max_opening = 0.0;    // m, widest object the fingers can close on
  double finger_length = 0.0;  // m, depth of the grasp from the tool origin
  Vec3 approach_axis = Vec3::UnitZ();
  Vec3 closing_axis = Vec3::UnitY();
};

struct ManipulatorDecl {
  std::string name;  // a planning constant (a `robot` of the bartender domain)
  std::string base_link;
  std::string tool_link;
  Pose tool_offset = Pose::Identity();  // tool frame in the tool link frame
  Gripper gripper;
  std::string path;  // JSON path, e.g. "robots[0].manipulators[1]"
};

// How a robot is reached in kvp-server's ros2 DDS profile (docs/ros2.md):
// its ROS 2 names, resolved (absolute). Written in the scene as
//   "ros2": {"namespace": "/<robot>", "joint_states": "joint_states",
//            "trajectory_controller": "joint_trajectory_controller",
//            "gripper": {"action": "gripper_controller/gripper_cmd" | "topic": "...",
//                        "open": 0.04, "closed": 0.0, "max_effort": 10.0}}
// every field optional (those are the defaults); relative names are in the
// namespace.
struct Ros2Names {
  std::string ns;                     // "/<robot>"
  std::string joint_states;           // sensor_msgs/msg/JointState topic
  std::string trajectory_controller;  // its joint_trajectory topic and follow_joint_trajectory action
  // The gripper: a control_msgs/action/GripperCommand action, or else a
  // std_msgs/msg/Float64MultiArray topic of a forward-command controller.
  std::string gripper_action;
  std::string gripper_topic;
  double gripper_open = 0.04;   // m (or rad): the position commanded to open
  double gripper_closed = 0.0;  // and to close
  double gripper_max_effort = 10.0;
  bool written = false;  // the scene file has "ros2" (sceneToJson writes it back)
};

struct RobotDecl {
  std::string name;
  std::string urdf;                        // absolute path
  std::string urdf_as_written;             // as written in the scene file
  std::vector<std::string> package_paths;  // absolute; searched for package:// URIs
  Pose base_pose = Pose::Identity();       // the URDF root link frame in the world
  std::map<std::string, double> home;      // joint name -> value (rad or m), as written
  // The home configuration: one value per actuated joint of the model (joints
  // not named in `home` take the model's neutral value). Empty when the
  // scene was loaded without load_robots.
  Eigen::VectorXd home_q;
  // The URDF parsed for kinematics only (links get no volumes); null when the
  // scene was loaded without load_robots. Shared, read-only.
  std::shared_ptr<const kinematics::RobotModel> model;
  std::vector<ManipulatorDecl> manipulators;
  Ros2Names ros2;
  std::string path;
};

// Where a grasp may hold an object, in the object frame: around `axis`
// (unit) at `height` along it, with the tool origin `standoff` from the axis.
struct GraspSpec {
  Vec3 axis = Vec3::UnitZ();
  double height = 0.0;             // m
  double standoff = 0.0;           // m
  double approach_distance = 0.1;  // m, pre-grasp back-off along the approach axis
  double retreat_distance = 0.1;   // m, post-grasp lift along the object's axis
};

struct ObjectType {
  std::string name;
  std::string domain_type;  // the planning type of its objects (default: name)
  std::vector<Shape> shapes;
  GraspSpec grasp;
  std::string path;
};

struct Obstacle {
  std::string name;
  std::vector<Shape> shapes;
  Pose pose = Pose::Identity();
  std::string path;
};

struct NamedLocation {
  std::string name;  // a planning constant (a `location`)
  // Where an object placed here stands: its frame in the world.
  Pose pose = Pose::Identity();
  bool rack = false;  // takes any number of objects (K(rack(l)) in the problem)
  std::string path;
};

struct SceneObject {
  std::string name;  // a planning constant
  int type = -1;     // index into Scene::objectTypes()
  Pose pose = Pose::Identity();
  // Index into Scene::locations(): the "at" field, or else the location whose
  // placement position lies within Scene::kAtTolerance of the pose; -1 if none.
  int location = -1;
  // Known attributes: predicate name -> truth (K(p(o)) or K(!p(o))). What is
  // not listed is not known and must be sensed.
  std::map<std::string, bool> attributes;
  std::string path;
};

// A camera's image (pixels): its principal point (cx, cy) with pixel centres
// at integer coordinates; depth images in units of depth_scale metres.
struct CameraIntrinsics {
  int width = 640, height = 480;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  double depth_scale = 0.001;
};

// A camera: it looks along +z of its frame (optical-frame convention, see
// geometry::viewCone); fov are full opening angles, range near..far.
// Without intrinsics its image is 640 x 480 with the principal point in the
// centre and the focal lengths the field of view gives.
struct Sensor {
  std::string name;
  Pose pose = Pose::Identity();
  double fov_x = 0.0, fov_y = 0.0;  // rad, in (0, pi)
  double near = 0.0, far = 0.0;     // m, 0 <= near < far
  std::optional<CameraIntrinsics> intrinsics;
  std::string path;
};

struct SceneOptions {
  // Parse every URDF (kinematics only) and check manipulator links and home
  // configurations against it.
  bool load_robots = true;
  // With load_robots: canonical folders every mesh a URDF names must lie in
  // (kinematics::UrdfOptions::file_roots); empty = anywhere. The server
  // passes its model roots for scenes that come in requests.
  std::vector<std::string> file_roots;

  // The scene's declarations only (load_robots false): for tools that need
  // names and poses, not kinematics.
  static SceneOptions withoutRobots() {
    SceneOptions o;
    o.load_robots = false;
    return o;
  }
};

class Scene {
 public:
  // How far (m) an object's position may lie from a location's placement
  // position and still be at that location.
  static constexpr double kAtTolerance = 0.02;
  // Largest allowed | |q| - 1 | of a pose's orientation quaternion.
  static constexpr double kQuaternionTolerance = 1e-6;
  // Largest |value| (m) of every coordinate, size and distance in a scene:
  // positions, box edges, radii, lengths, mesh scale factors, grasp and
  // gripper distances, sensor ranges. 10 km is far beyond any workcell and
  // catches unit mistakes and hostile values (an obstacle at z = 1e308
  // corrupted the collision tree), well inside the collision module's own
  // bound (geometry::kMaxAbsCoordinate).
  static constexpr double kMaxCoordinate = 1e4;

  // Reads a scene file. Relative paths inside it resolve against its folder.
  // @throws kvp::NotFoundError / kvp::IoError (the scene file itself),
  //   kvp::ParseError (malformed JSON), kvp::ValidationError (everything else).
  static Scene fromFile(const std::string& path, const SceneOptions& options = {});
  // As fromFile, from text in memory; `file` names it in errors, relative
  // paths resolve against `base_dir`.
  static Scene fromJson(const std::string& text, const std::string& file, const std::string& base_dir,
                        const SceneOptions& options = {});

  const std::string& name() const { return name_; }
  const std::string& file() const { return file_; }
  // 1 for a loaded scene; each derived snapshot (withObjectAt) counts up.
  // Extern answers are cached per (arguments, version).
  std::uint64_t version() const { return version_; }

  const std::vector<RobotDecl>& robots() const { return robots_; }
  const std::vector<ObjectType>& objectTypes() const { return object_types_; }
  const std::vector<Obstacle>& obstacles() const { return obstacles_; }
  const std::vector<SceneObject>& objects() const { return objects_; }
  const std::vector<NamedLocation>& locations() const { return locations_; }
  const std::vector<Sensor>& sensors() const { return sensors_; }

  // Index or -1.
  int findObject(const std::string& name) const;
  int findLocation(const std::string& name) const;
  int findObjectType(const std::string& name) const;
  // (robot index, manipulator index) of a manipulator, or nullopt.
  std::optional<std::pair<int, int>> findManipulator(const std::string& name) const;

  // A new snapshot in which `object` stands at `location` (its pose becomes
  // the location's placement pose), with version() + 1.
  // @throws kvp::NotFoundError for an unknown object or location,
  //   kvp::ValidationError if another object already stands at a non-rack location.
  Scene withObjectAt(const std::string& object, const std::string& location) const;

 private:
  friend class SceneReader;
  friend class SceneEditor;  // kvp/scene_edit.h
  Scene() = default;

  std::string name_;
  std::string file_;
  std::uint64_t version_ = 1;
  std::vector<RobotDecl> robots_;
  std::vector<ObjectType> object_types_;
  std::vector<Obstacle> obstacles_;
  std::vector<SceneObject> objects_;
  std::vector<NamedLocation> locations_;
  std::vector<Sensor> sensors_;
};

// A name usable in KVP notation (objects, locations, manipulators, types,
// predicates become planning constants and symbols): a letter or '_' first,
// then letters, digits and '_'.
bool isPlanningName(const std::string& s);

// --- what the extern library builds from a scene ---------------------------

// The chain base link frame of manipulator `m` of robot `r` in the world: the
// robot's base pose times the base link's pose in the URDF root frame at the
// home configuration (constant when only fixed joints lead to the base link,
// as for every arm the bartender scene uses).
// @throws kvp::ValidationError (at r.path) if the scene was loaded without load_robots.
Pose manipulatorBasePose(const RobotDecl& r, const ManipulatorDecl& m);

// The manipulator as kinematics sees it: its chain (base link to tool link
// plus the tool offset) at manipulatorBasePose. Same @throws.
kinematics::Manipulator makeManipulator(const RobotDecl& r, const ManipulatorDecl& m);

// Grasp sampling options for an object type held by a gripper: the type's
// grasp height, standoff and distances, the gripper's axes. The sampler works
// around the object's z axis: when grasp.axis is not z, turn the object pose
// by graspFrame first.
kinematics::GraspOptions graspOptions(const ObjectType& type, const Gripper& gripper);

// The object's frame turned so that its z axis is the type's grasp axis
// (a rotation about the origin; identity when the axis is z).
Pose graspFrame(const Pose& object, const ObjectType& type);

}  // namespace kvp
