#pragma once
// Joint-space paths: waypoints joined by straight segments (radians, metres
// for prismatic joints), one value per chain joint.

#include <Eigen/Core>
#include <vector>

#include "kinematics/chain.h"

namespace kvp::motion {

using JointPath = std::vector<Eigen::VectorXd>;

// @throws kvp::ValidationError naming the waypoint and joint: empty path,
//   wrong size, non-finite value, or a value outside the chain's limits.
void validatePath(const kinematics::Chain& chain, const JointPath& path);

// Σ of the Euclidean lengths of the segments.
double pathLength(const JointPath& path);

// The path with every segment cut into equal pieces no longer than
// `max_step` (max-norm over joints); keeps the original waypoints.
JointPath densify(const JointPath& path, double max_step);

}  // namespace kvp::motion
