#include "kvp/homing.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "motion/arm_checker.h"
#include "motion/planner.h"
#include "motion/trajectory.h"

namespace kvp::detail {
namespace {

std::string show(double v) {
  std::ostringstream o;
  o.precision(3);
  o << v;
  return o.str();
}

// `q` (the chain's joints of `arm`), checked to be finite and brought inside
// the joint limits it exceeds by at most the tolerance.
Eigen::VectorXd checkedConfiguration(const Arm& arm, const Eigen::VectorXd& q, double tolerance) {
  const kinematics::Chain& chain = arm.manipulator->chain;
  Eigen::VectorXd out = q;
  for (Eigen::Index j = 0; j < q.size(); ++j) {
    const std::string& joint = chain.jointNames()[static_cast<std::size_t>(j)];
    if (!std::isfinite(q[j])) throw ValidationError("homing: " + arm.name + " joint " + joint + " is not finite");
    const double lo = chain.lowerLimits()[j], hi = chain.upperLimits()[j];
    if (q[j] < lo - tolerance || q[j] > hi + tolerance) {
      throw ValidationError("homing: " + arm.name + " joint " + joint + " at " + show(q[j]) +
                            " is beyond its limits [" + show(lo) + ", " + show(hi) + "]");
    }
    out[j] = std::min(std::max(q[j], lo), hi);
  }
  return out;
}

// " (with A, B)": the world objects the arm's volume touches, or " (with
// itself)" when none does.
std::string touching(const collision::CollisionWorld& world, const geometry::ConvexSet& arm, double clearance) {
  const collision::CollisionVolume volume(arm);
  const collision::CollisionRequest request = collision::CollisionRequest::firstContact(clearance);
  collision::CollisionResult result;
  std::string names;
  for (std::size_t k = 0; k < world.size(); ++k) {
    if (!world.collide(volume, Pose::Identity(), k, request, result)) continue;
    names += (names.empty() ? "" : ", ") + (world.name(k).empty() ? "obstacle " + std::to_string(k) : world.name(k));
  }
  return names.empty() ? " (with itself)" : " (with " + names + ")";
}

}  // namespace

HomingPlan planHoming(const Geometry& g, const std::map<std::string, std::map<std::string, double>>& at,
                      const HomingOptions& options) {
  if (!(options.tolerance >= 0)) throw ValidationError("homing: the tolerance must be >= 0");
  // Where every arm stands now; arms of robots the caller does not name are home.
  std::vector<Eigen::VectorXd> now(g.arms.size());
  for (const auto& [robot, joints] : at) {
    if (std::none_of(g.arms.begin(), g.arms.end(), [&](const auto& a) { return a->robot == robot; }))
      throw NotFoundError("homing: the scene has no robot '" + robot + "' with a manipulator");
  }
  for (std::size_t i = 0; i < g.arms.size(); ++i) {
    const Arm& arm = *g.arms[i];
    now[i] = arm.home;
    auto robot = at.find(arm.robot);
    if (robot == at.end()) continue;
    const std::vector<std::string>& names = arm.manipulator->chain.jointNames();
    Eigen::VectorXd q(static_cast<Eigen::Index>(names.size()));
    for (std::size_t j = 0; j < names.size(); ++j) {
      auto v = robot->second.find(names[j]);
      if (v == robot->second.end())
        throw ValidationError("homing: the joint state of robot " + arm.robot + " lacks joint " + names[j] + " of " +
                              arm.name);
      q[static_cast<Eigen::Index>(j)] = v->second;
    }
    now[i] = checkedConfiguration(arm, q, std::max(options.tolerance, 1e-9));
  }

  HomingPlan out;
  for (std::size_t i = 0; i < g.arms.size(); ++i) {
    Arm& arm = *g.arms[i];
    if ((now[i] - arm.home).cwiseAbs().maxCoeff() <= options.tolerance) {
      out.at_home.push_back(arm.name);
      continue;
    }
    // The static world and every other arm where it stands at this point
    // (the arms homed before this one are home by then).
    collision::CollisionWorld world;
    for (std::size_t k = 0; k < g.world.size(); ++k) world.add(g.world.volume(k), g.world.pose(k), g.world.name(k));
    for (std::size_t k = 0; k < g.arms.size(); ++k) {
      if (k == i) continue;
      world.add(collision::CollisionVolume(armVolumeAt(*g.arms[k]->body, now[k])), Pose::Identity(),
                "arm " + g.arms[k]->name);
    }
    motion::ArmCollisionChecker checker(*arm.body, world, g.options.clearance);
    motion::PlanRequest request;
    request.start = now[i];
    request.goal = arm.home;
    request.time_limit = g.options.path_time_limit;
    request.resolution = g.options.path_resolution;
    request.seed = g.options.seed;
    const motion::PlanResult planned = motion::planPath(*arm.body, checker.validity(), request);
    if (!planned.ok()) {
      std::string why;
      switch (planned.status) {
        case motion::PlanStatus::kStartInvalid:
          why = "it stands in collision" + touching(world, armVolumeAt(*arm.body, now[i]), g.options.clearance);
          break;
        case motion::PlanStatus::kGoalInvalid: why = "its home configuration is blocked (by another arm)"; break;
        default: why = std::string("no free path within ") + show(request.time_limit) + " s"; break;
      }
      throw Error(ErrorCode::kConflict, "homing: " + arm.name + " has no way home: " + why);
    }
    ActionMotion m;
    m.id = static_cast<int>(out.motions.size());
    m.action = "home";
    m.manipulator = arm.name;
    m.robot = arm.robot;
    m.joint_names = arm.manipulator->chain.jointNames();
    m.from = "here";
    m.to = options.home_location;
    m.segments.push_back({MotionSegment::Kind::kMove, planned.path, false});
    try {
      m.seconds = motion::quinticTrajectory(arm.manipulator->chain, planned.path, g.options.trajectory).duration();
    } catch (const ValidationError&) {
      m.seconds = -1;
    }
    out.motions.push_back(std::move(m));
    now[i] = arm.home;
  }
  return out;
}

}  // namespace kvp::detail
