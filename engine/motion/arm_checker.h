#pragma once
// Collision checks of an arm against a static world (collision::CollisionWorld):
// the validity test behind straight-line checks and the OMPL planner.

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <vector>

#include "collision/world.h"
#include "motion/arm_body.h"

namespace kvp::motion {

// True if the chain configuration is allowed. Must be thread-compatible
// (called from one thread at a time per planner).
using StateValidity = std::function<bool(const Eigen::VectorXd& q)>;

class ArmCollisionChecker {
 public:
  // `clearance` (m, >= 0): parts closer than this to an obstacle collide.
  // The arm and world must outlive the checker.
  // @throws kvp::ValidationError on a negative clearance.
  ArmCollisionChecker(const ArmBody& arm, const collision::CollisionWorld& world, double clearance = 0.0);

  // True if no part touches (or comes within `clearance` of) any world object.
  // Not thread-safe (uses scratch); make one checker per thread.
  bool valid(const Eigen::VectorXd& q) const;
  // The parts in contact at q (indices into ArmBody::parts()).
  std::vector<std::size_t> contacts(const Eigen::VectorXd& q) const;
  std::int64_t checks() const { return checks_; }

  StateValidity validity() const {
    return [this](const Eigen::VectorXd& q) { return valid(q); };
  }

 private:
  const ArmBody& arm_;
  const collision::CollisionWorld& world_;
  double clearance_;
  std::vector<collision::CollisionVolume> volumes_;
  mutable std::vector<Pose> poses_, frames_;
  mutable collision::WorldResult result_;
  mutable std::int64_t checks_ = 0;
};

}  // namespace kvp::motion
