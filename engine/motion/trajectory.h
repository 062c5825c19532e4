#pragma once
// Quintic trajectories in configuration space (the KVP paper, Section III-D):
// each path segment is a rest-to-rest quintic q(t) = a + (b - a) s(t/T) with
// s(τ) = 10τ³ - 15τ⁴ + 6τ⁵ (zero velocity and acceleration at both ends),
// and T the shortest duration for which no joint exceeds its velocity limit
// (peak 1.875 |Δq|/T) or acceleration limit (peak 10/√3 |Δq|/T²).
//
// Units: seconds, radians (metres), rad/s, rad/s².

#include <Eigen/Core>
#include <vector>

#include "kinematics/chain.h"
#include "motion/path.h"

namespace kvp::motion {

struct TrajectoryOptions {
  // Per-joint acceleration limits (rad/s² or m/s²); a single value applies
  // to every joint. Required: URDF has no acceleration limits.
  Eigen::VectorXd max_acceleration = Eigen::VectorXd::Constant(1, 2.0);
  // Per-joint velocity limits; empty = the chain's URDF limits.
  Eigen::VectorXd max_velocity;
  // Fraction (0, 1] of the velocity and acceleration limits to use.
  double scale = 1.0;
};

struct TrajectorySample {
  double time = 0.0;
  Eigen::VectorXd position, velocity, acceleration;
};

class Trajectory {
 public:
  Trajectory() = default;
  double duration() const { return times_.empty() ? 0.0 : times_.back(); }
  std::size_t segments() const { return durations_.size(); }
  // Start time of each waypoint (waypoints().size() == segments() + 1).
  const std::vector<double>& waypointTimes() const { return times_; }
  const JointPath& waypoints() const { return waypoints_; }
  // State at time t, clamped to [0, duration()].
  TrajectorySample at(double t) const;
  // Samples every `dt` seconds from 0, plus one at duration().
  // @throws kvp::ValidationError if dt <= 0.
  std::vector<TrajectorySample> sample(double dt) const;

 private:
  friend Trajectory quinticTrajectory(const kinematics::Chain&, const JointPath&, const TrajectoryOptions&);
  JointPath waypoints_;
  std::vector<double> durations_, times_;
};

// @throws kvp::ValidationError naming the joint: a velocity limit of 0 (not
//   given in the URDF and not overridden), non-positive acceleration limits,
//   wrong sizes, or an invalid path (validatePath).
Trajectory quinticTrajectory(const kinematics::Chain& chain, const JointPath& path,
                             const TrajectoryOptions& options = {});

}  // namespace kvp::motion
