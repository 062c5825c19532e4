// The geometric work behind the externs (geometer.h).

#include "kvp/geometer.h"

#include <atomic>
#include <chrono>
#include <sstream>
#include <tuple>

#include "collision/collide.h"
#include "kinematics/grasp.h"
#include "kvp/timing_table.h"
#include "motion/planner.h"

namespace kvp::detail {
namespace {

using collision::CollisionVolume;

// Collision-free IK solutions whose paths are tried per location (nearest
// to home first) before giving up.
constexpr int kMaxPathTries = 4;
std::atomic<std::uint64_t> next_swept_id{1};  // ids of swept volumes, unique in the process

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

Geometer::Geometer(const Scene& scene, const Geometry& g, TimingRegistry* timing)
    : scene_(scene), g_(g), timing_(timing ? *timing : scratch_) {}

std::shared_ptr<const Visit> Geometer::visit(int arm, int location) {
  {
    std::lock_guard<std::mutex> lock(g_.mutex);
    auto it = g_.visits.find({arm, location});
    if (it != g_.visits.end()) return it->second;
  }
  auto v = std::make_shared<Visit>(computeVisit(arm, location));
  std::lock_guard<std::mutex> lock(g_.mutex);
  return g_.visits.emplace(std::make_pair(arm, location), std::move(v)).first->second;
}

bool Geometer::handsClear(int r, int x, int s, int y) {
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

bool Geometer::inView(const std::string& what, int sensor) {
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

const CollisionVolume* Geometer::parkedVolume(int arm, int location, std::shared_ptr<const Visit>& keep) {
  if (location == kHome) return &g_.arms[static_cast<std::size_t>(arm)]->home_volume;
  keep = visit(arm, location);
  return keep->ok ? &keep->parked_volume : nullptr;
}

bool Geometer::computeHandsClear(int r, int x, int s, int y) {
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
bool Geometer::sweptFree(const Arm& arm, const motion::JointPath& path, motion::SweptVolume& sv) {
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
bool Geometer::legFree(const Arm& arm, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  motion::SweptVolume sv;
  if (sweptFree(arm, {a, b}, sv)) return true;
  ScopedTimer t(timing_, timing::kCollisionChecking);
  std::int64_t checks = 0;
  bool ok = motion::segmentValid(*arm.body, arm.checker->validity(), a, b, g_.options.path_resolution, &checks);
  timing_.count(timing::kCollisionCalls, checks);
  return ok;
}

// IK at approach, grasp and retreat of every grasp candidate at location li
// for the scene's first object type, nearest to home first.
std::vector<kinematics::GraspSolution> Geometer::graspSolutions(const Arm& arm, int li) {
  ScopedTimer t(timing_, timing::kMotionPlanning);
  const ObjectType& type = scene_.objectTypes()[0];
  Pose object = graspFrame(g_.location_poses[static_cast<std::size_t>(li)], type);
  auto candidates = kinematics::graspCandidates(arm.manipulator->base_pose.inverse() * object, arm.grasp);
  return kinematics::solveGrasps(*arm.ik, candidates, arm.home);
}

// Are the approach, grasp and retreat configurations free of the static world?
bool Geometer::graspFree(const Arm& arm, const kinematics::GraspSolution& s) {
  ScopedTimer t(timing_, timing::kCollisionChecking);
  timing_.count(timing::kCollisionCalls, 3);
  return arm.checker->valid(s.approach) && arm.checker->valid(s.grasp) && arm.checker->valid(s.retreat);
}

// The path home -> in -> grasp -> retreat through `s` and its swept volume,
// free of the static world: as one swept volume if that is free, else leg by
// leg (the short legs at the grasp by dense checks, the leg from home
// replanned when blocked). False, with `reason`, if there is none.
bool Geometer::graspPath(const Arm& arm, const kinematics::GraspSolution& s, bool rack, motion::JointPath& path,
                         motion::SweptVolume& sv, std::string& reason) {
  // A rack is entered from above (its rim would stop a side approach).
  const Eigen::VectorXd& in = rack ? s.retreat : s.approach;
  path = {arm.home, in, s.grasp, s.retreat};
  timing_.count(timing::kPathCalls);
  if (sweptFree(arm, path, sv)) return true;
  // Leg by leg: the short legs by dense checks, the long one replanned.
  if (!legFree(arm, in, s.grasp) || !legFree(arm, s.grasp, s.retreat)) {
    reason = "the approach or retreat at the grasp collides";
    return false;
  }
  motion::JointPath first;
  if (!homeLeg(arm, in, first, reason)) return false;
  path = first;
  path.push_back(s.grasp);
  path.push_back(s.retreat);
  motion::SweptVolumeOptions so;
  so.tolerance = g_.options.swept_tolerance;
  sv = motion::sweptVolume(*arm.body, path, so);
  return true;
}

// The leg from home to `in`: straight if free, else planned by OMPL. False,
// with `reason`, if OMPL finds none.
bool Geometer::homeLeg(const Arm& arm, const Eigen::VectorXd& in, motion::JointPath& leg, std::string& reason) {
  leg = {arm.home, in};
  if (legFree(arm, arm.home, in)) return true;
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
    reason = std::string("no path from home to the approach pose (") + motion::toString(planned.status) + ")";
    return false;
  }
  leg = planned.path;
  return true;
}

Visit Geometer::computeVisit(int ai, int li) {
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
  const std::vector<kinematics::GraspSolution> solutions = graspSolutions(arm, li);
  if (solutions.empty()) {
    v.reason = "no IK solution for any grasp";
    return v;
  }
  v.reason = "every grasp collides with the static world";
  const bool rack = scene_.locations()[static_cast<std::size_t>(li)].rack;
  int tries = 0;
  for (std::size_t k = 0; k < solutions.size() && tries < kMaxPathTries; ++k) {
    const auto& s = solutions[k];
    if (!graspFree(arm, s)) continue;
    ++tries;
    motion::JointPath path;
    motion::SweptVolume sv;
    if (!graspPath(arm, s, rack, path, sv, v.reason)) continue;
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

}  // namespace kvp::detail
