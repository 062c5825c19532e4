#include "kvp/arm_moves.h"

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

// The value of chain joint `j` of `arm`, checked to be finite and within the
// joint's limits, or beyond them by at most `tolerance` (then brought inside).
double checkedJoint(const Arm& arm, Eigen::Index j, double value, double tolerance, const char* what) {
  const kinematics::Chain& chain = arm.manipulator->chain;
  const std::string& joint = chain.jointNames()[static_cast<std::size_t>(j)];
  if (!std::isfinite(value))
    throw ValidationError(std::string(what) + ": " + arm.name + " joint " + joint + " is not finite");
  const double lo = chain.lowerLimits()[j], hi = chain.upperLimits()[j];
  if (value < lo - tolerance || value > hi + tolerance) {
    throw ValidationError(std::string(what) + ": " + arm.name + " joint " + joint + " at " + show(value) +
                          " is beyond its limits [" + show(lo) + ", " + show(hi) + "]");
  }
  return std::min(std::max(value, lo), hi);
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

// A live joint state may lie this far (rad or m) beyond a limit, as an arm
// stopped at speed overshoots a little; it is taken to be at the limit.
constexpr double kLiveBeyondLimits = 0.05;

bool near(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double tolerance) {
  return (a - b).cwiseAbs().maxCoeff() <= tolerance;
}

}  // namespace

std::vector<Eigen::VectorXd> armsAt(const Geometry& g, const JointsByRobot& at, double tolerance) {
  for (const auto& [robot, joints] : at) {
    if (std::none_of(g.arms.begin(), g.arms.end(), [&](const auto& a) { return a->robot == robot; }))
      throw NotFoundError("the scene has no robot '" + robot + "' with a manipulator");
  }
  std::vector<Eigen::VectorXd> now(g.arms.size());
  for (std::size_t i = 0; i < g.arms.size(); ++i) {
    const Arm& arm = *g.arms[i];
    now[i] = arm.home;
    auto robot = at.find(arm.robot);
    if (robot == at.end()) continue;
    const std::vector<std::string>& names = arm.manipulator->chain.jointNames();
    for (std::size_t j = 0; j < names.size(); ++j) {
      auto v = robot->second.find(names[j]);
      if (v == robot->second.end())
        throw ValidationError("the joint state of robot " + arm.robot + " lacks joint " + names[j] + " of " + arm.name);
      const auto index = static_cast<Eigen::Index>(j);
      now[i][index] = checkedJoint(arm, index, v->second, std::max(tolerance, kLiveBeyondLimits), "joint state");
    }
  }
  return now;
}

ArmMoves planMoves(const Geometry& g, std::vector<Eigen::VectorXd> now,
                   const std::vector<std::optional<Eigen::VectorXd>>& goals, const std::string& action,
                   const MoveOptions& options) {
  ArmMoves out;
  for (std::size_t i = 0; i < g.arms.size(); ++i) {
    const Arm& arm = *g.arms[i];
    if (!goals[i]) continue;
    const Eigen::VectorXd& goal = *goals[i];
    if (near(now[i], goal, options.tolerance)) {
      out.unmoved.push_back(arm.name);
      continue;
    }
    // The static world and every other arm where it stands at this point
    // (the arms moved before this one are at their goals by then).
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
    request.goal = goal;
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
        case motion::PlanStatus::kGoalInvalid:
          why = "the goal is in collision" + touching(world, armVolumeAt(*arm.body, goal), g.options.clearance);
          break;
        default: why = "no free path within " + show(request.time_limit) + " s"; break;
      }
      throw Error(ErrorCode::kConflict, action + ": " + arm.name + " has no free way: " + why);
    }
    ActionMotion m = armMotion(arm, static_cast<int>(out.motions.size()), action);
    m.from = near(now[i], arm.home, options.tolerance) ? options.home_location : "";
    m.to = near(goal, arm.home, options.tolerance) ? options.home_location : "";
    m.segments.push_back({MotionSegment::Kind::kMove, planned.path, false});
    try {
      m.seconds = motion::quinticTrajectory(arm.manipulator->chain, planned.path, g.options.trajectory).duration();
    } catch (const ValidationError&) {
      m.seconds = -1;
    }
    out.motions.push_back(std::move(m));
    now[i] = goal;
  }
  return out;
}

ArmMoves homeMoves(const Geometry& g, const JointsByRobot& at, const MoveOptions& options) {
  if (!(options.tolerance >= 0)) throw ValidationError("home: the tolerance must be >= 0");
  std::vector<std::optional<Eigen::VectorXd>> goals;
  for (const auto& arm : g.arms) goals.emplace_back(arm->home);
  return planMoves(g, armsAt(g, at, options.tolerance), goals, "home", options);
}

ArmMoves targetMoves(const Geometry& g, const JointsByRobot& at, const std::string& robot,
                     const std::map<std::string, double>& target, const MoveOptions& options) {
  if (!(options.tolerance >= 0)) throw ValidationError("move: the tolerance must be >= 0");
  std::vector<Eigen::VectorXd> now = armsAt(g, at, options.tolerance);
  if (std::none_of(g.arms.begin(), g.arms.end(), [&](const auto& a) { return a->robot == robot; }))
    throw NotFoundError("the scene has no robot '" + robot + "' with a manipulator");
  if (target.empty()) throw ValidationError("move: no joint to move", Location{"", 0, 0, "joints"});
  std::vector<std::optional<Eigen::VectorXd>> goals(g.arms.size());
  std::map<std::string, bool> used;
  for (const auto& [joint, value] : target) used[joint] = false;
  std::string known;
  for (std::size_t i = 0; i < g.arms.size(); ++i) {
    const Arm& arm = *g.arms[i];
    if (arm.robot != robot) continue;
    const std::vector<std::string>& names = arm.manipulator->chain.jointNames();
    for (std::size_t j = 0; j < names.size(); ++j) {
      known += (known.empty() ? "" : ", ") + names[j];
      auto t = target.find(names[j]);
      if (t == target.end()) continue;
      if (!goals[i]) goals[i] = now[i];
      const auto index = static_cast<Eigen::Index>(j);
      (*goals[i])[index] = checkedJoint(arm, index, t->second, 1e-9, "move");
      used[names[j]] = true;
    }
  }
  for (const auto& [joint, found] : used) {
    if (!found)
      throw ValidationError(
          "move: robot " + robot + " has no arm joint '" + joint + "' (its arms' joints: " + known + ")",
          Location{"", 0, 0, "joints." + joint});
  }
  return planMoves(g, std::move(now), goals, "move", options);
}

}  // namespace kvp::detail
