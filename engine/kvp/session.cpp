// kvp::Session: the extern library over kinematics, motion and collision.
//
// What is computed, once per (manipulator, location) and cached for the
// session's life (and kept by Session::update when the static scene is
// unchanged):
//   visit(r, l)  grasp candidates at l for the scene's first object type, IK
//                at grasp, approach and retreat (solveGrasps), and the path
//                home -> approach -> grasp -> retreat, free of the static
//                world: first as one swept volume (exact, continuous), else
//                leg by leg with dense checks, the first leg replanned by
//                OMPL when its straight line is blocked. Its swept volume
//                SV(r, l) and the arm's volume parked at the retreat pose.
// Every arm carries the envelope of a held object at all times (the object
// type's volume at the grasp, lifted kSupportGap so that an object standing
// on its support does not touch it), so one volume serves both the empty
// and the loaded hand. Objects standing in the scene are not obstacles.

#include "kvp/session.h"

#include <chrono>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <tuple>

#include "collision/collide.h"
#include "collision/world.h"
#include "core/error.h"
#include "geometry/decompose.h"
#include "geometry/view_cone.h"
#include "geometry/volume_cache.h"
#include "kinematics/forward.h"
#include "kinematics/grasp.h"
#include "kinematics/ik.h"
#include "kinematics/link_volume.h"
#include "knowledge/report.h"
#include "knowledge/task.h"
#include "knowledge/validate.h"
#include "kvp/timing_table.h"
#include "motion/arm_body.h"
#include "motion/arm_checker.h"
#include "motion/planner.h"
#include "motion/swept_volume.h"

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

namespace {

using collision::CollisionVolume;
using Clock = std::chrono::steady_clock;

// How far a held object's envelope is lifted above the object's own base.
constexpr double kSupportGap = 0.02;
// Collision-free IK solutions whose paths are tried per location (nearest
// to home first) before giving up.
constexpr int kMaxPathTries = 4;
constexpr int kHome = -1;                     // a location index meaning "at home"
std::atomic<std::uint64_t> next_swept_id{1};  // ids of swept volumes, unique in the process

geometry::ConvexSet shapesVolume(const std::vector<Shape>& shapes, const kinematics::MeshVolumeLoader& loader) {
  geometry::ConvexSet out;
  for (const auto& s : shapes) {
    geometry::ConvexSet v = shapeVolume(s, loader);
    for (auto& b : v.bodies) out.bodies.push_back(std::move(b));
  }
  return out;
}

// Does `moving` (world frame) come within `tolerance` of `other` at
// `other_pose`? Only the bodies whose boxes come that near are prepared for
// the narrow phase: a swept volume has a hundred bodies, of which a few are
// ever near any one obstacle.
bool nearCollides(const geometry::ConvexSet& moving, const CollisionVolume& other, const Pose& other_pose,
                  double tolerance) {
  geometry::Aabb box;
  const geometry::Aabb& local = other.aabb();
  if (local.empty()) return false;
  for (int corner = 0; corner < 8; ++corner) {
    Vec3 c((corner & 1) ? local.max.x() : local.min.x(), (corner & 2) ? local.max.y() : local.min.y(),
           (corner & 4) ? local.max.z() : local.min.z());
    box.extend(other_pose * c);
  }
  box.min.array() -= tolerance;
  box.max.array() += tolerance;
  geometry::ConvexSet near;
  for (const auto& b : moving.bodies) {
    if (b.aabb().overlaps(box)) near.bodies.push_back(b);
  }
  if (near.bodies.empty()) return false;
  return collision::collides(CollisionVolume(near, collision::kAutoId, CollisionVolume::Faces::kLazy), Pose::Identity(),
                             other, other_pose, tolerance);
}

}  // namespace

// One manipulator, prepared.
struct Arm {
  std::string name, robot;
  int robot_index = -1;
  std::unique_ptr<kinematics::Manipulator> manipulator;
  std::unique_ptr<motion::ArmBody> body;
  std::unique_ptr<kinematics::IkSolver> ik;
  kinematics::GraspOptions grasp;
  Eigen::VectorXd home;
  CollisionVolume home_volume;  // world frame
  // The checker keeps scratch: one computation of this arm at a time.
  std::unique_ptr<motion::ArmCollisionChecker> checker;
  std::mutex checker_mutex;
};

// What visiting a location takes for one arm.
struct Visit {
  bool ok = false;
  std::string reason;
  motion::JointPath path;  // home ... approach, grasp, retreat
  std::size_t grasp_index = 0;
  geometry::ConvexSet swept;  // SV(r, l), world frame
  collision::VolumeId swept_id = 0;
  double margin = 0;
  Eigen::VectorXd parked;         // the retreat configuration
  CollisionVolume parked_volume;  // the arm there, world frame
};

// The static part of a scene, prepared; shared by the sessions of
// successive versions of a scene whose static part is unchanged.
struct Geometry {
  SessionOptions options;
  std::unique_ptr<geometry::VolumeCache> volume_cache;
  std::vector<std::shared_ptr<const kinematics::RobotModel>> models;  // with link volumes
  std::vector<geometry::ConvexSet> type_volumes;                      // per object type, own frame
  collision::CollisionWorld world;                                    // static obstacles
  std::vector<std::unique_ptr<Arm>> arms;
  std::map<std::string, int> arm_index;
  std::map<std::string, int> location_index;
  std::vector<Pose> location_poses;
  std::vector<std::string> location_names;
  std::vector<CollisionVolume> cones;  // per sensor, world frame
  std::map<std::string, int> sensor_index;
  std::string fingerprint;

  // The caches; guarded by mutex_. Values are computed outside the lock.
  mutable std::mutex mutex;
  mutable std::map<std::pair<int, int>, std::shared_ptr<const Visit>> visits;  // (arm, location)
  mutable std::map<std::tuple<int, int, int, int>, bool> hands;
  mutable std::map<std::string, bool> views;  // "<x>|<sensor>|<pose>"
  mutable std::map<std::string, std::pair<std::int64_t, std::int64_t>> calls;

  void count(const std::string& name, bool hit) const {
    std::lock_guard<std::mutex> lock(mutex);
    auto& c = calls[name];
    ++c.first;
    if (hit) ++c.second;
  }
};

namespace {

// Everything that makes up the static scene, for Session::update.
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

// The world-frame volume of an arm at chain configuration q.
geometry::ConvexSet armVolumeAt(const motion::ArmBody& body, const Eigen::VectorXd& q) {
  std::vector<Pose> poses, frames;
  body.partPoses(q, poses, frames);
  geometry::ConvexSet out;
  for (std::size_t p = 0; p < body.parts().size(); ++p) {
    for (const auto& b : body.parts()[p].volume.bodies) out.bodies.push_back(b.transformed(poses[p]));
  }
  return out;
}

std::shared_ptr<Geometry> prepareGeometry(const Scene& scene, const SessionOptions& options, TimingRegistry* timing) {
  auto g = std::make_shared<Geometry>();
  g->options = options;
  if (!options.cache_folder.empty()) g->volume_cache = std::make_unique<geometry::VolumeCache>(options.cache_folder);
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
    g->world.add(CollisionVolume(shapesVolume(b.shapes, loader)), b.pose, b.name);
  }
  t.add(timing::kVolumeSimplification, std::chrono::nanoseconds(volume_ns));

  ScopedTimer robots(t, timing::kRobotSetup);
  for (std::size_t ri = 0; ri < scene.robots().size(); ++ri) {
    const RobotDecl& r = scene.robots()[ri];
    const kinematics::RobotModel& model = *g->models[ri];
    for (const auto& m : r.manipulators) {
      auto arm = std::make_unique<Arm>();
      arm->name = m.name;
      arm->robot = r.name;
      arm->robot_index = static_cast<int>(ri);
      arm->manipulator = std::make_unique<kinematics::Manipulator>(
          model, kinematics::ManipulatorSpec{m.name, m.base_link, m.tool_link, m.tool_offset},
          manipulatorBasePose(r, m));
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
        held = g->type_volumes[0].transformed(c.grasp.inverse() * turn.inverse() * lift);
      }
      arm->body = std::make_unique<motion::ArmBody>(model, *arm->manipulator, r.home_q, held);
      arm->checker = std::make_unique<motion::ArmCollisionChecker>(*arm->body, g->world, options.clearance);
      arm->home_volume = CollisionVolume(armVolumeAt(*arm->body, arm->home));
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

// The geometric work behind the externs, for one plan (or check): times go
// to that plan's registry.
class Geometer {
 public:
  Geometer(const Scene& scene, const Geometry& g, TimingRegistry* timing)
      : scene_(scene), g_(g), timing_(timing ? *timing : scratch_) {}

  std::shared_ptr<const Visit> visit(int arm, int location) {
    {
      std::lock_guard<std::mutex> lock(g_.mutex);
      auto it = g_.visits.find({arm, location});
      if (it != g_.visits.end()) return it->second;
    }
    auto v = std::make_shared<Visit>(computeVisit(arm, location));
    std::lock_guard<std::mutex> lock(g_.mutex);
    return g_.visits.emplace(std::make_pair(arm, location), std::move(v)).first->second;
  }

  // Does arm r's motion between home and x miss arm s parked at y?
  bool handsClear(int r, int x, int s, int y) {
    if (r == s) return true;
    auto key = std::make_tuple(r, x, s, y);
    {
      std::lock_guard<std::mutex> lock(g_.mutex);
      auto it = g_.hands.find(key);
      if (it != g_.hands.end()) {
        ++hits_;
        return it->second;
      }
    }
    bool clear = computeHandsClear(r, x, s, y);
    std::lock_guard<std::mutex> lock(g_.mutex);
    g_.hands.emplace(key, clear);
    return clear;
  }

  bool inView(const std::string& what, int sensor) {
    Pose pose;
    int type = 0;
    if (auto l = g_.location_index.find(what); l != g_.location_index.end()) {
      pose = g_.location_poses[static_cast<std::size_t>(l->second)];
    } else if (int o = scene_.findObject(what); o >= 0) {
      pose = scene_.objects()[static_cast<std::size_t>(o)].pose;
      type = scene_.objects()[static_cast<std::size_t>(o)].type;
    } else {
      return false;
    }
    if (g_.type_volumes.empty()) return false;
    std::ostringstream key;
    key.precision(17);
    key << what << '|' << sensor << '|' << pose.matrix().topRows<3>();
    {
      std::lock_guard<std::mutex> lock(g_.mutex);
      auto it = g_.views.find(key.str());
      if (it != g_.views.end()) return it->second;
    }
    bool seen;
    {
      ScopedTimer t(timing_, timing::kCollisionChecking);
      timing_.count(timing::kCollisionCalls);
      seen = collision::collides(g_.cones[static_cast<std::size_t>(sensor)], Pose::Identity(),
                                 CollisionVolume(g_.type_volumes[static_cast<std::size_t>(type)]), pose);
    }
    std::lock_guard<std::mutex> lock(g_.mutex);
    g_.views.emplace(key.str(), seen);
    return seen;
  }

  // The arm's volume at a parking place (home or a visited location), or
  // nullptr if it cannot be there.
  const CollisionVolume* parkedVolume(int arm, int location, std::shared_ptr<const Visit>& keep) {
    if (location == kHome) return &g_.arms[static_cast<std::size_t>(arm)]->home_volume;
    keep = visit(arm, location);
    return keep->ok ? &keep->parked_volume : nullptr;
  }

  std::int64_t hits() const { return hits_; }

 private:
  bool computeHandsClear(int r, int x, int s, int y) {
    std::shared_ptr<const Visit> keep_x, keep_y;
    const CollisionVolume* other = parkedVolume(s, y, keep_y);
    if (!other) return false;  // s cannot be parked at y: nothing to say, so no
    ScopedTimer t(timing_, timing::kCollisionChecking);
    timing_.count(timing::kCollisionCalls);
    if (x == kHome) {
      const CollisionVolume& home = g_.arms[static_cast<std::size_t>(r)]->home_volume;
      return !collision::collides(home, Pose::Identity(), *other, Pose::Identity(), g_.options.clearance);
    }
    keep_x = visit(r, x);
    if (!keep_x->ok) return false;
    return !nearCollides(keep_x->swept, *other, Pose::Identity(), g_.options.clearance + keep_x->margin);
  }

  // True if the swept volume of `path` stays clear of the static world
  // (within clearance + its own margin). Fills `sv`.
  bool sweptFree(const Arm& arm, const motion::JointPath& path, motion::SweptVolume& sv) {
    motion::SweptVolumeOptions so;
    so.tolerance = g_.options.swept_tolerance;
    sv = motion::sweptVolume(*arm.body, path, so);
    timing_.add(timing::kRobotVolumes, std::chrono::nanoseconds(static_cast<std::int64_t>(sv.stats.sampling_ms * 1e6)));
    timing_.add(timing::kSweptVolumes,
                std::chrono::nanoseconds(static_cast<std::int64_t>((sv.stats.merging_ms + sv.stats.hulls_ms) * 1e6)));
    ScopedTimer t(timing_, timing::kCollisionChecking);
    for (std::size_t i = 0; i < g_.world.size(); ++i) {
      timing_.count(timing::kCollisionCalls);
      if (nearCollides(sv.volume, g_.world.volume(i), g_.world.pose(i), g_.options.clearance + sv.margin)) {
        return false;
      }
    }
    return true;
  }

  // A straight leg a -> b: free if its swept volume is, else by dense checks.
  bool legFree(const Arm& arm, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    motion::SweptVolume sv;
    if (sweptFree(arm, {a, b}, sv)) return true;
    ScopedTimer t(timing_, timing::kCollisionChecking);
    std::int64_t checks = 0;
    bool ok = motion::segmentValid(*arm.body, arm.checker->validity(), a, b, g_.options.path_resolution, &checks);
    timing_.count(timing::kCollisionCalls, checks);
    return ok;
  }

  Visit computeVisit(int ai, int li) {
    Visit v;
    if (li == kHome) {
      v.reason = "home is not a place to grasp at";
      return v;
    }
    if (scene_.objectTypes().empty()) {
      v.reason = "the scene has no object type to grasp";
      return v;
    }
    Arm& arm = *g_.arms[static_cast<std::size_t>(ai)];
    std::lock_guard<std::mutex> lock(arm.checker_mutex);
    std::vector<kinematics::GraspSolution> solutions;
    {
      ScopedTimer t(timing_, timing::kMotionPlanning);
      const ObjectType& type = scene_.objectTypes()[0];
      Pose object = graspFrame(g_.location_poses[static_cast<std::size_t>(li)], type);
      auto candidates = kinematics::graspCandidates(arm.manipulator->base_pose.inverse() * object, arm.grasp);
      solutions = kinematics::solveGrasps(*arm.ik, candidates, arm.home);
    }
    if (solutions.empty()) {
      v.reason = "no IK solution for any grasp";
      return v;
    }
    v.reason = "every grasp collides with the static world";
    const bool rack = scene_.locations()[static_cast<std::size_t>(li)].rack;
    int tries = 0;
    for (std::size_t k = 0; k < solutions.size() && tries < kMaxPathTries; ++k) {
      const auto& s = solutions[k];
      bool valid;
      {
        ScopedTimer t(timing_, timing::kCollisionChecking);
        timing_.count(timing::kCollisionCalls, 3);
        valid = arm.checker->valid(s.approach) && arm.checker->valid(s.grasp) && arm.checker->valid(s.retreat);
      }
      if (!valid) continue;
      ++tries;
      // A rack is entered from above (its rim would stop a side approach).
      const Eigen::VectorXd& in = rack ? s.retreat : s.approach;
      motion::JointPath path{arm.home, in, s.grasp, s.retreat};
      motion::SweptVolume sv;
      timing_.count(timing::kPathCalls);
      if (!sweptFree(arm, path, sv)) {
        // Leg by leg: the short legs by dense checks, the long one replanned.
        if (!legFree(arm, in, s.grasp) || !legFree(arm, s.grasp, s.retreat)) {
          v.reason = "the approach or retreat at the grasp collides";
          continue;
        }
        motion::JointPath first{arm.home, in};
        if (!legFree(arm, arm.home, in)) {
          motion::PlanRequest request;
          request.start = arm.home;
          request.goal = in;
          request.time_limit = g_.options.path_time_limit;
          request.resolution = g_.options.path_resolution;
          request.seed = g_.options.seed;
          motion::PlanResult planned;
          {
            ScopedTimer t(timing_, timing::kMotionPlanning);
            planned = motion::planPath(*arm.body, arm.checker->validity(), request);
          }
          timing_.count(timing::kCollisionCalls, planned.stats.checks);
          if (!planned.ok()) {
            v.reason = std::string("no path from home to the approach pose (") + motion::toString(planned.status) + ")";
            continue;
          }
          first = planned.path;
        }
        path = first;
        path.push_back(s.grasp);
        path.push_back(s.retreat);
        motion::SweptVolumeOptions so;
        so.tolerance = g_.options.swept_tolerance;
        sv = motion::sweptVolume(*arm.body, path, so);
      }
      v.ok = true;
      v.reason.clear();
      v.grasp_index = path.size() - 2;
      v.path = std::move(path);
      v.swept = std::move(sv.volume);
      v.swept_id = next_swept_id.fetch_add(1);
      v.margin = sv.margin;
      v.parked = s.retreat;
      {
        ScopedTimer t(timing_, timing::kRobotVolumes);
        v.parked_volume = CollisionVolume(armVolumeAt(*arm.body, v.parked));
      }
      return v;
    }
    return v;
  }

  const Scene& scene_;
  const Geometry& g_;
  TimingRegistry scratch_;
  TimingRegistry& timing_;
  std::int64_t hits_ = 0;
};

// The externs of the bartender domain family over a Geometer.
class SceneExterns final : public knowledge::ExternRegistry {
 public:
  SceneExterns(const Scene& scene, std::shared_ptr<const Geometry> g, TimingRegistry* timing, std::string home = "home")
      : g_(std::move(g)), geometer_(scene, *g_, timing), home_(std::move(home)) {}

  bool provides(const std::string& name, std::size_t arity) const override {
    return (name == "isReachable" && arity == 2) || (name == "handsClear" && arity == 4) ||
           (name == "inView" && arity == 2);
  }

  bool evaluate(const std::string& name, const std::vector<std::string>& args) override {
    if (name == "isReachable") {
      int l = location(args[0]), r = arm(args[1]);
      bool hit = l >= 0 && r >= 0 && cached(r, l);
      g_->count(name, hit);
      return l >= 0 && r >= 0 && geometer_.visit(r, l)->ok;
    }
    if (name == "handsClear") {
      int r = arm(args[0]), x = placeOrHome(args[1]), s = arm(args[2]), y = placeOrHome(args[3]);
      if (r < 0 || s < 0 || x == kUnknown || y == kUnknown) return false;
      std::int64_t before = geometer_.hits();
      bool clear = geometer_.handsClear(r, x, s, y);
      g_->count(name, geometer_.hits() > before);
      return clear;
    }
    if (name == "inView") {
      auto c = g_->sensor_index.find(args[1]);
      g_->count(name, false);
      return c != g_->sensor_index.end() && geometer_.inView(args[0], c->second);
    }
    throw UnsupportedError("the scene answers no extern '" + name + "'");
  }

  Geometer& geometer() { return geometer_; }

 private:
  static constexpr int kUnknown = -2;
  int arm(const std::string& n) const {
    auto it = g_->arm_index.find(n);
    return it == g_->arm_index.end() ? -1 : it->second;
  }
  int location(const std::string& n) const {
    auto it = g_->location_index.find(n);
    return it == g_->location_index.end() ? -1 : it->second;
  }
  int placeOrHome(const std::string& n) const {
    if (n == home_) return kHome;
    int l = location(n);
    return l < 0 ? kUnknown : l;
  }
  bool cached(int r, int l) const {
    std::lock_guard<std::mutex> lock(g_->mutex);
    return g_->visits.count({r, l}) > 0;
  }

  std::shared_ptr<const Geometry> g_;
  Geometer geometer_;
  std::string home_;
};

}  // namespace

struct Session::Impl {
  std::shared_ptr<const Scene> scene;
  std::shared_ptr<const Geometry> geometry;
  std::vector<TimingRegistry::Entry> definition;  // the domain-definition times of the geometry
};

Session::Session(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

std::shared_ptr<const Session> Session::create(std::shared_ptr<const Scene> scene, const SessionOptions& options,
                                               TimingRegistry* timing) {
  if (!scene) throw ValidationError("Session::create: no scene");
  for (const auto& r : scene->robots()) {
    if (!r.model) {
      throw ValidationError("robot '" + r.name + "' has no model: load the scene with SceneOptions::load_robots",
                            Location{scene->file(), 0, 0, r.path});
    }
  }
  if (!(options.clearance >= 0) || !(options.swept_tolerance > 0) || !(options.path_resolution > 0) ||
      !(options.path_time_limit > 0)) {
    throw ValidationError(
        "session options: clearance must be >= 0 and the swept tolerance, path resolution and "
        "path time limit > 0");
  }
  TimingRegistry local;
  auto impl = std::make_shared<Impl>();
  impl->scene = std::move(scene);
  {
    ScopedTimer t(local, timing::kDomainDefinition);
    impl->geometry = prepareGeometry(*impl->scene, options, &local);
  }
  impl->definition = local.entries();
  if (timing) timing->merge(local);
  return std::make_shared<const Session>(std::move(impl));
}

std::shared_ptr<const Session> Session::update(std::shared_ptr<const Scene> next, TimingRegistry* timing) const {
  if (!next) throw ValidationError("Session::update: no scene");
  if (staticFingerprint(*next) != impl_->geometry->fingerprint) {
    return create(std::move(next), impl_->geometry->options, timing);
  }
  // Only objects changed: the geometry and every cached answer stay valid
  // (answers about objects are keyed by their poses).
  auto impl = std::make_shared<Impl>();
  impl->scene = std::move(next);
  impl->geometry = impl_->geometry;
  impl->definition = impl_->definition;
  return std::make_shared<const Session>(std::move(impl));
}

const Scene& Session::scene() const { return *impl_->scene; }
const std::shared_ptr<const Scene>& Session::scenePtr() const { return impl_->scene; }
const SessionOptions& Session::options() const { return impl_->geometry->options; }

std::unique_ptr<knowledge::ExternRegistry> Session::externs() const {
  return std::make_unique<SceneExterns>(*impl_->scene, impl_->geometry, nullptr);
}

namespace {

int armIndex(const Geometry& g, const std::string& name) {
  auto it = g.arm_index.find(name);
  if (it == g.arm_index.end()) throw NotFoundError("no manipulator '" + name + "' in the scene");
  return it->second;
}

int placeIndex(const Geometry& g, const std::string& name, const std::string& home) {
  if (name == home) return kHome;
  auto it = g.location_index.find(name);
  if (it == g.location_index.end()) throw NotFoundError("no location '" + name + "' in the scene");
  return it->second;
}

}  // namespace

ReachAnswer Session::reachable(const std::string& location, const std::string& manipulator) const {
  const Geometry& g = *impl_->geometry;
  int r = armIndex(g, manipulator);
  int l = placeIndex(g, location, "");
  Geometer geo(*impl_->scene, g, nullptr);
  auto v = geo.visit(r, l);
  return {v->ok, v->reason, v->path};
}

bool Session::handsClear(const std::string& moving, const std::string& to, const std::string& other,
                         const std::string& other_at) const {
  const Geometry& g = *impl_->geometry;
  Geometer geo(*impl_->scene, g, nullptr);
  return geo.handsClear(armIndex(g, moving), placeIndex(g, to, "home"), armIndex(g, other),
                        placeIndex(g, other_at, "home"));
}

bool Session::inView(const std::string& object_or_location, const std::string& sensor) const {
  const Geometry& g = *impl_->geometry;
  auto c = g.sensor_index.find(sensor);
  if (c == g.sensor_index.end()) throw NotFoundError("no sensor '" + sensor + "' in the scene");
  if (!g.location_index.count(object_or_location) && impl_->scene->findObject(object_or_location) < 0) {
    throw NotFoundError("no object or location '" + object_or_location + "' in the scene");
  }
  Geometer geo(*impl_->scene, g, nullptr);
  return geo.inView(object_or_location, c->second);
}

geometry::ConvexSet Session::sweptVolume(const std::string& manipulator, const std::string& location) const {
  const Geometry& g = *impl_->geometry;
  int r = armIndex(g, manipulator);
  int l = placeIndex(g, location, "");
  Geometer geo(*impl_->scene, g, nullptr);
  auto v = geo.visit(r, l);
  return v->ok ? v->swept : geometry::ConvexSet{};
}

Session::CacheStats Session::cacheStats() const {
  const Geometry& g = *impl_->geometry;
  std::lock_guard<std::mutex> lock(g.mutex);
  CacheStats s;
  s.entries = static_cast<std::int64_t>(g.visits.size() + g.hands.size() + g.views.size());
  s.calls = g.calls;
  return s;
}

// --- plans -------------------------------------------------------------------

namespace {

// How an action of the domain moves an arm, read from its effects: which
// parameter is the arm, where it goes (the assignment armAt(?r) = X), and
// whether the hand closes (del handEmpty(?r)) or opens (add handEmpty(?r)).
struct ActionKinematics {
  int arm_param = -1;
  int target_param = -1;  // a location parameter, or -1 with to_home
  bool to_home = false;
  int gripper = 0;  // +1 close, -1 open, 0 none
};

ActionKinematics readAction(const knowledge::Domain& d, const knowledge::ActionDecl& a, const SceneProblemOptions& o) {
  ActionKinematics k;
  int arm_at = o.arm_location.empty() ? -1 : d.findFunction(o.arm_location);
  int hand_empty = o.hand_empty.empty() ? -1 : d.findPredicate(o.hand_empty);
  int home = d.findConstant(o.home_location);
  for (const auto& e : a.effects) {
    using K = knowledge::Effect::Kind;
    if (e.kind == K::kAssign && e.add && arm_at >= 0 && e.lhs.kind == knowledge::Term::Kind::kFunction &&
        e.lhs.id == arm_at && e.lhs.args.size() == 1 && e.lhs.args[0].kind == knowledge::Term::Kind::kVariable) {
      k.arm_param = e.lhs.args[0].id;
      if (e.rhs.kind == knowledge::Term::Kind::kVariable) k.target_param = e.rhs.id;
      if (e.rhs.kind == knowledge::Term::Kind::kConstant && e.rhs.id == home) k.to_home = true;
    }
    if (e.kind == K::kAtom && e.db == knowledge::Database::kKf && hand_empty >= 0 && e.atom.predicate == hand_empty &&
        !e.negative && e.atom.args.size() == 1 && e.atom.args[0].kind == knowledge::Term::Kind::kVariable) {
      k.gripper = e.add ? -1 : +1;
      if (k.arm_param < 0) k.arm_param = e.atom.args[0].id;
    }
  }
  return k;
}

nlohmann::json pathJson(const motion::JointPath& path) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& q : path) {
    nlohmann::json row = nlohmann::json::array();
    for (int i = 0; i < q.size(); ++i) row.push_back(q[i]);
    out.push_back(row);
  }
  return out;
}

int placeOf(const Geometry& g, const std::string& name) {
  auto it = g.location_index.find(name);
  return it == g.location_index.end() ? kHome : it->second;
}

// Per arm: its place at the start of a plan (home unless `start` says).
std::vector<int> startPlaces(const Geometry& g, const std::map<std::string, std::string>& start) {
  std::vector<int> at(g.arms.size(), kHome);
  for (const auto& [arm, place] : start) {
    auto it = g.arm_index.find(arm);
    if (it != g.arm_index.end()) at[static_cast<std::size_t>(it->second)] = placeOf(g, place);
  }
  return at;
}

class MotionBuilder {
 public:
  MotionBuilder(const knowledge::Domain& domain, const Geometry& g, Geometer& geo, const SceneProblemOptions& o,
                ScenePlanResult& out)
      : domain_(domain), g_(g), geo_(geo), o_(o), out_(out) {}

  // Walks the plan from the root with every arm where it starts.
  void build(const knowledge::Plan& plan) {
    std::vector<int> at = startPlaces(g_, out_.start_at);
    std::vector<std::vector<int>> seen(plan.nodes.size());
    walk(plan, plan.root, at, seen);
  }

 private:
  void walk(const knowledge::Plan& plan, int node, std::vector<int> at, std::vector<std::vector<int>>& seen) {
    while (node >= 0) {
      const auto& n = plan.nodes[static_cast<std::size_t>(node)];
      if (n.kind == knowledge::PlanNode::Kind::kDone) return;
      if (n.kind == knowledge::PlanNode::Kind::kBranch) {
        for (const auto& [label, child] : n.on) walk(plan, child, at, seen);
        return;
      }
      auto& s = seen[static_cast<std::size_t>(node)];
      if (s == at) return;  // this subplan from this arm state is done
      if (!s.empty()) {
        // Cannot happen: a subplan is shared only between states that agree
        // on everything it writes (docs/language.md section 4.7), and a
        // motion's arm and its places are read from the armAt it assigns.
        throw Error(ErrorCode::kInternal, "plan node " + std::to_string(node) +
                                              " is reached with the arms in different places; motions need a tree");
      }
      s = at;
      action(node, n, at);
      node = n.next;
    }
  }

  void action(int node, const knowledge::PlanNode& n, std::vector<int>& at) {
    int a = domain_.findAction(n.action);
    if (a < 0) return;
    const auto& decl = domain_.actions[static_cast<std::size_t>(a)];
    ActionKinematics k = readAction(domain_, decl, o_);
    if (k.arm_param < 0 || static_cast<std::size_t>(k.arm_param) >= n.args.size()) return;
    auto ai = g_.arm_index.find(n.args[static_cast<std::size_t>(k.arm_param)]);
    if (ai == g_.arm_index.end()) return;
    int r = ai->second;
    int from = at[static_cast<std::size_t>(r)];
    int to = kHome;
    if (!k.to_home) {
      if (k.target_param < 0 || static_cast<std::size_t>(k.target_param) >= n.args.size()) return;
      auto li = g_.location_index.find(n.args[static_cast<std::size_t>(k.target_param)]);
      if (li == g_.location_index.end()) return;
      to = li->second;
    }
    auto key = std::make_tuple(r, from, to, k.gripper, n.action);
    auto it = ids_.find(key);
    if (it == ids_.end()) it = ids_.emplace(key, make(n.action, r, from, to, k.gripper)).first;
    out_.node_motion[node] = it->second;
    at[static_cast<std::size_t>(r)] = to;
  }

  int make(const std::string& action, int r, int from, int to, int gripper) {
    const Arm& arm = *g_.arms[static_cast<std::size_t>(r)];
    ActionMotion m;
    m.id = static_cast<int>(out_.motions.size());
    m.action = action;
    m.manipulator = arm.name;
    m.robot = arm.robot;
    m.joint_names = arm.manipulator->chain.jointNames();
    m.from = from == kHome ? o_.home_location : g_.location_names[static_cast<std::size_t>(from)];
    m.to = to == kHome ? o_.home_location : g_.location_names[static_cast<std::size_t>(to)];
    motion::JointPath move;
    if (from != kHome) {
      auto v = geo_.visit(r, from);
      KVP_ASSERT(v->ok, "a plan parks an arm only where it can go");
      move.assign(v->path.rbegin(), v->path.rend());  // back home the way it came
    }
    if (to == kHome) {
      if (move.empty()) move.push_back(arm.home);
      m.segments.push_back({MotionSegment::Kind::kMove, move, false});
    } else {
      auto v = geo_.visit(r, to);
      KVP_ASSERT(v->ok, "a plan moves an arm only where it can go");
      if (!move.empty()) move.pop_back();  // home, again first of the next leg
      move.insert(move.end(), v->path.begin(), v->path.begin() + static_cast<long>(v->grasp_index) + 1);
      m.segments.push_back({MotionSegment::Kind::kMove, move, false});
      if (gripper != 0) m.segments.push_back({MotionSegment::Kind::kGripper, {}, gripper > 0});
      m.segments.push_back({MotionSegment::Kind::kMove,
                            motion::JointPath(v->path.begin() + static_cast<long>(v->grasp_index), v->path.end()),
                            false});
      m.swept_volume = v->swept_id;
    }
    out_.motions.push_back(std::move(m));
    return out_.motions.back().id;
  }

  const knowledge::Domain& domain_;
  const Geometry& g_;
  Geometer& geo_;
  const SceneProblemOptions& o_;
  ScenePlanResult& out_;
  std::map<std::tuple<int, int, int, int, std::string>, int> ids_;
};

// Dense re-check of one motion: each configuration along it, at the path
// resolution, against the static world and the other arms where they are
// parked (`at`), touching counts. Returns "" or what failed.
std::string recheckMotion(const ActionMotion& m, const std::vector<int>& at, const Geometry& g, Geometer& geo) {
  int ai = g.arm_index.at(m.manipulator);
  const Arm& arm = *g.arms[static_cast<std::size_t>(ai)];
  collision::CollisionWorld world;
  for (std::size_t i = 0; i < g.world.size(); ++i) world.add(g.world.volume(i), g.world.pose(i), g.world.name(i));
  std::vector<std::shared_ptr<const Visit>> keep(at.size());
  for (std::size_t s = 0; s < at.size(); ++s) {
    if (static_cast<int>(s) == ai) continue;
    const CollisionVolume* parked = geo.parkedVolume(static_cast<int>(s), at[s], keep[s]);
    if (parked) world.add(*parked, Pose::Identity(), g.arms[s]->name);
  }
  motion::ArmCollisionChecker checker(*arm.body, world, 0.0, false, false);
  for (const auto& seg : m.segments) {
    if (seg.kind != MotionSegment::Kind::kMove) continue;
    for (std::size_t i = 0; i + 1 < seg.path.size(); ++i) {
      if (!motion::segmentValid(*arm.body, checker.validity(), seg.path[i], seg.path[i + 1],
                                g.options.path_resolution)) {
        return "motion " + std::to_string(m.id) + " (" + m.action + " of " + m.manipulator + " from " + m.from +
               " to " + m.to + ") touches the static world or a parked arm";
      }
    }
  }
  return "";
}

}  // namespace

std::string Session::recheck(const knowledge::Plan& plan, const ScenePlanResult& result) const {
  const Geometry& g = *impl_->geometry;
  Geometer geo(*impl_->scene, g, nullptr);
  std::set<std::pair<int, std::vector<int>>> done;  // (motion, arm places) already checked
  std::string failure;
  // Walks every root-to-leaf path, keeping where each arm is.
  std::function<void(int, std::vector<int>)> walk = [&](int node, std::vector<int> at) {
    while (node >= 0 && failure.empty()) {
      const auto& n = plan.nodes.at(static_cast<std::size_t>(node));
      if (n.kind == knowledge::PlanNode::Kind::kDone) return;
      if (n.kind == knowledge::PlanNode::Kind::kBranch) {
        for (const auto& [label, child] : n.on) walk(child, at);
        return;
      }
      auto it = result.node_motion.find(node);
      if (it != result.node_motion.end()) {
        const ActionMotion& m = result.motions.at(static_cast<std::size_t>(it->second));
        auto arm = g.arm_index.find(m.manipulator);
        if (arm == g.arm_index.end()) {
          failure = "motion " + std::to_string(m.id) + " moves an unknown manipulator '" + m.manipulator + "'";
          return;
        }
        if (at[static_cast<std::size_t>(arm->second)] != placeOf(g, m.from)) {
          failure = "motion " + std::to_string(m.id) + " of " + m.manipulator + " starts at " + m.from +
                    ", but the plan has the arm elsewhere";
          return;
        }
        if (done.emplace(m.id, at).second) failure = recheckMotion(m, at, g, geo);
        at[static_cast<std::size_t>(arm->second)] = placeOf(g, m.to);
      }
      node = n.next;
    }
  };
  walk(plan.root, startPlaces(g, result.start_at));
  return failure;
}

ScenePlanResult Session::plan(const knowledge::Domain& domain, const ScenePlanRequest& request) const {
  ScenePlanResult out;
  out.timing = std::make_shared<TimingRegistry>();
  TimingRegistry& timing = *out.timing;
  for (const auto& e : impl_->definition) timing.add(e.name, std::chrono::nanoseconds(e.nanos), e.count);
  const Geometry& g = *impl_->geometry;
  knowledge::Task task;
  out.start_at = request.problem.arm_at;
  {
    ScopedTimer t(timing, timing::kSceneProblem);
    out.problem_text = sceneProblemText(*impl_->scene, domain, request.problem);
    task = sceneTask(*impl_->scene, domain, request.problem);
  }
  SceneExterns externs(*impl_->scene, impl_->geometry, &timing, request.problem.home_location);
  std::unique_ptr<knowledge::GroundTask> ground;
  {
    ScopedTimer t(timing, timing::kPlanning);
    ground = std::make_unique<knowledge::GroundTask>(task.domain, task.problem, &externs, &timing);
    {
      ScopedTimer s(timing, timing::kSearch);
      out.result = knowledge::makePlanner(request.search)->solve(*ground, request.limits);
    }
    if (out.result.status == knowledge::PlanStatus::kSolved) {
      ScopedTimer m(timing, timing::kMotions);
      MotionBuilder(task.domain, g, externs.geometer(), request.problem, out).build(out.result.plan);
    }
  }
  if (request.validate && out.result.status == knowledge::PlanStatus::kSolved) {
    knowledge::PlanCheck check = knowledge::validatePlan(*ground, out.result.plan);
    if (!check.valid) throw Error(ErrorCode::kInternal, "the plan found does not validate: " + check.str());
    std::string motion = recheck(out.result.plan, out);
    if (!motion.empty()) throw Error(ErrorCode::kInternal, "a planned motion fails its re-check: " + motion);
  }

  knowledge::Solution report;  // (temporary: Session::plan moves onto solveTask)
  report.result = out.result;
  for (const auto& [name, counts] : ground->externCountsByName()) {
    report.externs.push_back({name, counts.first, counts.second, timing.get("planning/externs/" + name).millis()});
  }
  report.timing = out.timing;
  nlohmann::json j = knowledge::toJson(report);
  nlohmann::json motions = nlohmann::json::array();
  for (const auto& m : out.motions) {
    nlohmann::json segs = nlohmann::json::array();
    for (const auto& s : m.segments) {
      if (s.kind == MotionSegment::Kind::kMove) {
        segs.push_back({{"move", pathJson(s.path)}});
      } else {
        segs.push_back({{"gripper", s.close ? "close" : "open"}});
      }
    }
    motions.push_back({{"id", m.id},
                       {"action", m.action},
                       {"manipulator", m.manipulator},
                       {"robot", m.robot},
                       {"from", m.from},
                       {"to", m.to},
                       {"joints", m.joint_names},
                       {"segments", segs},
                       {"swept_volume", m.swept_volume}});
  }
  nlohmann::json nodes = nlohmann::json::object();
  for (const auto& [node, id] : out.node_motion) nodes[std::to_string(node)] = id;
  j["motions"] = motions;
  j["node_motions"] = nodes;
  j["scene"] = {{"name", impl_->scene->name()}, {"version", impl_->scene->version()}};
  out.json = j.dump();
  return out;
}

}  // namespace kvp
