#pragma once
// Joint-space path planning for one manipulator: the straight line when it is
// free, else an OMPL geometric planner (RRTConnect by default, any of
// knownPlanners() by name), then shortcutting. OMPL stays inside planner.cpp.
//
// Collision checks along a segment are spaced so that no point of the arm
// moves more than `resolution` metres between two checks (bound: the L1 joint
// step times ArmBody::maxReach()). Thin obstacles below that size can slip
// between checks; the swept volume (swept_volume.h) is the exact test.
//
// Outcomes are values (PlanStatus); only bad input throws.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/timing.h"
#include "motion/arm_body.h"
#include "motion/arm_checker.h"
#include "motion/path.h"

namespace kvp::motion {

struct PlanRequest {
  Eigen::VectorXd start, goal;  // chain configurations
  std::string planner = "RRTConnect";
  double time_limit = 2.0;   // s, for the OMPL planner
  double resolution = 0.01;  // m, largest arm displacement between checks
  int shortcut_iterations = 100;
  std::uint64_t seed = 1;  // sampling and shortcutting: same request, same path
  double range = 0.0;      // OMPL planner range (rad); 0 = OMPL's default
};

enum class PlanStatus {
  kStraightLine,  // the straight segment is free
  kPlanned,       // OMPL found a path
  kNoPath,        // OMPL found none within the time limit
  kStartInvalid,  // the start configuration collides
  kGoalInvalid,   // the goal configuration collides
};

const char* toString(PlanStatus status);

struct PlanStats {
  std::int64_t checks = 0;  // validity checks
  double straight_ms = 0, ompl_ms = 0, shortcut_ms = 0;
  std::size_t raw_waypoints = 0;  // OMPL's path before shortcutting
};

struct PlanResult {
  PlanStatus status = PlanStatus::kNoPath;
  JointPath path;  // start ... goal, each segment checked at the resolution
  PlanStats stats;
  bool ok() const { return status == PlanStatus::kStraightLine || status == PlanStatus::kPlanned; }
};

// Planner names accepted in PlanRequest::planner.
std::vector<std::string> knownPlanners();

// True if every check along the straight segment a → b passes (a and b included).
bool segmentValid(const ArmBody& arm, const StateValidity& valid, const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                  double resolution, std::int64_t* checks = nullptr);

// @throws kvp::ValidationError: sizes, limits, non-positive resolution or
//   time limit, unknown planner name (the message lists the known ones).
// Timing goes to `timing` (may be null) under "motion/plan/...".
PlanResult planPath(const ArmBody& arm, const StateValidity& valid, const PlanRequest& request,
                    TimingRegistry* timing = nullptr);

}  // namespace kvp::motion
