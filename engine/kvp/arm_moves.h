#pragma once
// Internal to engine/kvp (see session.h, Session::homing and Session::moveTo):
// moving arms from wherever they stand — after a failed or cancelled
// execution an arm may have stopped between places, and a person may ask
// for an arm at a joint configuration.

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "kvp/session.h"
#include "kvp/session_geometry.h"

namespace kvp::detail {

// Where every arm of `g` stands, read from `at` (robot -> joint -> position;
// the arms of a robot it does not name are home). @throws as Session::homing.
std::vector<Eigen::VectorXd> armsAt(const Geometry& g, const JointsByRobot& at, double tolerance);

// One motion (action `action`) per arm with a goal in `goals` (indexed as
// g.arms) that it is not already at, one arm after the other, each free of
// the static world and of the other arms where they stand at that point.
// @throws kvp::Error kConflict (an arm with no free way).
ArmMoves planMoves(const Geometry& g, std::vector<Eigen::VectorXd> now,
                   const std::vector<std::optional<Eigen::VectorXd>>& goals, const std::string& action,
                   const MoveOptions& options);

// Session::homing and Session::moveTo.
ArmMoves homeMoves(const Geometry& g, const JointsByRobot& at, const MoveOptions& options);
ArmMoves targetMoves(const Geometry& g, const JointsByRobot& at, const std::string& robot,
                     const std::map<std::string, double>& target, const MoveOptions& options);

}  // namespace kvp::detail
