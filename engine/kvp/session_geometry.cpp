// The static part of a scene, prepared for a Session (session_geometry.h).
//
// Every arm carries the envelope of a held object at all times (the object
// type's volume at the grasp, lifted kSupportGap so that an object standing
// on its support does not touch it), so one volume serves both the empty
// and the loaded hand. Objects standing in the scene are not obstacles.

#include "kvp/session_geometry.h"

#include <chrono>
#include <sstream>

#include "core/error.h"
#include "geometry/view_cone.h"
#include "kinematics/link_volume.h"
#include "kvp/timing_table.h"

namespace kvp {

geometry::ConvexSet shapeVolume(const Shape& shape, const kinematics::MeshVolumeLoader& loader) {
  geometry::ConvexSet set;
  switch (shape.kind) {
    case Shape::Kind::kBox: set.bodies.push_back(geometry::ConvexBody::box(shape.size)); break;
    case Shape::Kind::kCylinder:
      set.bodies.push_back(geometry::ConvexBody::cylinder(shape.radius, shape.length));
      break;
    case Shape::Kind::kSphere: set.bodies.push_back(geometry::ConvexBody::sphere(shape.radius)); break;
    case Shape::Kind::kMesh: set = loader(shape.mesh, shape.scale); break;
  }
  return set.transformed(shape.origin);
}

namespace detail {
namespace {

using collision::CollisionVolume;
using Clock = std::chrono::steady_clock;

// How far a held object's envelope is lifted above the object's own base.
constexpr double kSupportGap = 0.02;

geometry::ConvexSet shapesVolume(const std::vector<Shape>& shapes, const kinematics::MeshVolumeLoader& loader) {
  geometry::ConvexSet out;
  for (const auto& s : shapes) {
    geometry::ConvexSet v = shapeVolume(s, loader);
    for (auto& b : v.bodies) out.bodies.push_back(std::move(b));
  }
  return out;
}

// Manipulator `m` of robot `ri`, prepared: chain, IK, the body carrying the
// held object's envelope, the checker against the static world, the volume
// at home.
std::unique_ptr<Arm> makeArm(const Scene& scene, const Geometry& g, std::size_t ri, const ManipulatorDecl& m) {
  const RobotDecl& r = scene.robots()[ri];
  const kinematics::RobotModel& model = *g.models[ri];
  auto arm = std::make_unique<Arm>();
  arm->name = m.name;
  arm->robot = r.name;
  arm->robot_index = static_cast<int>(ri);
  arm->manipulator = std::make_unique<kinematics::Manipulator>(
      model, kinematics::ManipulatorSpec{m.name, m.base_link, m.tool_link, m.tool_offset}, manipulatorBasePose(r, m));
  const kinematics::Chain& chain = arm->manipulator->chain;
  arm->ik = kinematics::makeIkSolver(chain);
  arm->home = chain.fromModel(r.home_q);
  geometry::ConvexSet held;
  if (!scene.objectTypes().empty()) {
    const ObjectType& type = scene.objectTypes()[0];
    arm->grasp = graspOptions(type, m.gripper);
    // The object in the tool frame at a grasp: the same for every
    // candidate of an object symmetric about its grasp axis.
    kinematics::GraspCandidate c = kinematics::graspCandidates(Pose::Identity(), arm->grasp).front();
    Pose lift = Pose::Identity();
    lift.translation() = Vec3(0, 0, kSupportGap);
    Pose turn = graspFrame(Pose::Identity(), type);
    held = g.type_volumes[0].transformed(c.grasp.inverse() * turn.inverse() * lift);
  }
  arm->body = std::make_unique<motion::ArmBody>(model, *arm->manipulator, r.home_q, held);
  arm->checker = std::make_unique<motion::ArmCollisionChecker>(*arm->body, g.world, g.options.clearance);
  arm->home_volume = CollisionVolume(armVolumeAt(*arm->body, arm->home));
  return arm;
}

}  // namespace

std::string staticFingerprint(const Scene& s) {
  std::ostringstream o;
  o.precision(17);
  auto pose = [&](const Pose& p) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) o << p.matrix()(i, j) << ',';
  };
  auto shapes = [&](const std::vector<Shape>& v) {
    for (const auto& sh : v) {
      o << static_cast<int>(sh.kind) << sh.mesh << sh.scale.transpose() << sh.size.transpose() << sh.radius
        << sh.length;
      pose(sh.origin);
    }
  };
  for (const auto& r : s.robots()) {
    o << "R" << r.name << r.urdf;
    pose(r.base_pose);
    o << r.home_q.transpose();
    for (const auto& m : r.manipulators) {
      o << "M" << m.name << m.base_link << m.tool_link << m.gripper.max_opening << m.gripper.finger_length
        << m.gripper.approach_axis.transpose() << m.gripper.closing_axis.transpose();
      pose(m.tool_offset);
    }
  }
  for (const auto& t : s.objectTypes()) {
    o << "T" << t.name << t.grasp.axis.transpose() << t.grasp.height << t.grasp.standoff << t.grasp.approach_distance
      << t.grasp.retreat_distance;
    shapes(t.shapes);
  }
  for (const auto& b : s.obstacles()) {
    o << "O" << b.name;
    pose(b.pose);
    shapes(b.shapes);
  }
  for (const auto& l : s.locations()) {
    o << "L" << l.name << l.rack;
    pose(l.pose);
  }
  for (const auto& c : s.sensors()) {
    o << "S" << c.name << c.fov_x << c.fov_y << c.near << c.far;
    pose(c.pose);
  }
  return o.str();
}

ActionMotion armMotion(const Arm& arm, int id, const std::string& action) {
  ActionMotion m;
  m.id = id;
  m.action = action;
  m.manipulator = arm.name;
  m.robot = arm.robot;
  m.joint_names = arm.manipulator->chain.jointNames();
  return m;
}

geometry::ConvexSet armVolumeAt(const motion::ArmBody& body, const Eigen::VectorXd& q, bool held) {
  std::vector<Pose> poses, frames;
  body.partPoses(q, poses, frames);
  geometry::ConvexSet out;
  for (std::size_t p = 0; p < body.parts().size(); ++p) {
    if (!held && body.parts()[p].link < 0) continue;
    for (const auto& b : body.parts()[p].volume.bodies) out.bodies.push_back(b.transformed(poses[p]));
  }
  return out;
}

std::shared_ptr<Geometry> prepareGeometry(const Scene& scene, const SessionOptions& options, TimingRegistry* timing) {
  auto g = std::make_shared<Geometry>();
  g->options = options;
  if (!options.cache_folder.empty())
    g->volume_cache = std::make_unique<geometry::VolumeCache>(options.cache_folder, options.shared_volumes);
  kinematics::MeshVolumeLoader decomposing = kinematics::decomposingMeshLoader({}, g->volume_cache.get());
  TimingRegistry scratch;
  TimingRegistry& t = timing ? *timing : scratch;
  std::int64_t volume_ns = 0;
  // Every mesh goes through one timed loader: the volume simplification row.
  kinematics::MeshVolumeLoader loader = [&](const std::string& file, const Vec3& scale) {
    auto start = Clock::now();
    geometry::ConvexSet set = decomposing(file, scale);
    volume_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - start).count();
    return set;
  };
  {
    ScopedTimer robots(t, timing::kRobotSetup);
    for (const auto& r : scene.robots()) {
      kinematics::UrdfOptions uo;
      uo.package_paths = r.package_paths;
      uo.volume_builder = kinematics::makeVolumeBuilder({16, 1, loader});
      g->models.push_back(std::make_shared<kinematics::RobotModel>(kinematics::RobotModel::fromUrdfFile(r.urdf, uo)));
    }
  }
  for (const auto& type : scene.objectTypes()) g->type_volumes.push_back(shapesVolume(type.shapes, loader));
  for (const auto& b : scene.obstacles()) {
    try {
      g->world.add(CollisionVolume(shapesVolume(b.shapes, loader)), b.pose, b.name);
    } catch (const ValidationError& e) {
      // The collision module's refusals (a body beyond its coordinate
      // bound: a large mesh scaled up) know no scene; a mesh file's own
      // errors name the file.
      if (!e.where().empty()) throw;
      throw ValidationError("obstacle '" + b.name + "': " + e.message(), Location{scene.file(), 0, 0, b.path});
    }
  }
  t.add(timing::kVolumeSimplification, std::chrono::nanoseconds(volume_ns));

  ScopedTimer robots(t, timing::kRobotSetup);
  for (std::size_t ri = 0; ri < scene.robots().size(); ++ri) {
    for (const auto& m : scene.robots()[ri].manipulators) {
      std::unique_ptr<Arm> arm = makeArm(scene, *g, ri, m);
      g->arm_index[m.name] = static_cast<int>(g->arms.size());
      g->arms.push_back(std::move(arm));
    }
  }
  for (std::size_t i = 0; i < scene.locations().size(); ++i) {
    g->location_index[scene.locations()[i].name] = static_cast<int>(i);
    g->location_poses.push_back(scene.locations()[i].pose);
    g->location_names.push_back(scene.locations()[i].name);
  }
  for (std::size_t i = 0; i < scene.sensors().size(); ++i) {
    const Sensor& c = scene.sensors()[i];
    g->cones.emplace_back(geometry::viewCone(c.fov_x, c.fov_y, c.near, c.far, c.pose));
    g->sensor_index[c.name] = static_cast<int>(i);
  }
  g->fingerprint = staticFingerprint(scene);
  return g;
}

}  // namespace detail
}  // namespace kvp
