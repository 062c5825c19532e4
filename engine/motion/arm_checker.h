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

// Self-collision: the arm's parts against each other and against the links
// it does not move (ArmBody::staticParts), except pairs that are adjacent in
// the tree (a link and its parent) or already in contact at the rest
// configuration (e.g. a held object and the fingers, overlapping meshes).
class ArmCollisionChecker {
 public:
  // `clearance` (m, >= 0): parts closer than this to an obstacle collide
  // (self-collision pairs use contact only). The arm and world must outlive
  // the checker. @throws kvp::ValidationError on a negative clearance.
  // `prune`: leave out self pairs that provably never touch (provenApart).
  ArmCollisionChecker(const ArmBody& arm, const collision::CollisionWorld& world, double clearance = 0.0,
                      bool self_collision = true, bool prune = true);

  // True if no part touches (or comes within `clearance` of) any world
  // object, nor another part or the static robot (when enabled).
  // Not thread-safe (uses scratch); make one checker per thread.
  bool valid(const Eigen::VectorXd& q) const;
  // The parts in contact with the world at q (indices into ArmBody::parts()).
  std::vector<std::size_t> contacts(const Eigen::VectorXd& q) const;
  // Self-collision pairs checked: (part, part) with both indices into parts(),
  // or (part, kStatic + s) for static part s.
  static constexpr std::size_t kStatic = std::size_t{1} << 20;
  const std::vector<std::pair<std::size_t, std::size_t>>& selfPairs() const { return pairs_; }
  // Pairs left out because they provably never touch (see provenApart).
  std::size_t prunedPairs() const { return pruned_; }
  std::int64_t checks() const { return checks_; }

  StateValidity validity() const {
    return [this](const Eigen::VectorXd& q) { return valid(q); };
  }

 private:
  const ArmBody& arm_;
  const collision::CollisionWorld& world_;
  double clearance_;
  std::vector<collision::CollisionVolume> volumes_, self_volumes_, static_volumes_;
  std::vector<std::pair<std::size_t, std::size_t>> pairs_;
  bool selfCollides(const std::vector<Pose>& poses) const;
  // True if the pair can be shown never to touch: at most kMaxProofJoints
  // chain joints move one relative to the other, and branch and bound over
  // their joint box (distance at a box centre minus Σ reach·half-width)
  // proves a positive distance everywhere within kProofBudget evaluations.
  bool provenApart(std::size_t a, std::size_t b) const;
  static constexpr int kMaxProofJoints = 2;
  static constexpr int kProofBudget = 3000;
  std::size_t pruned_ = 0;
  mutable collision::CollisionResult pair_result_;
  mutable std::vector<geometry::Aabb> boxes_, static_boxes_;
  mutable std::vector<Pose> poses_, frames_;
  mutable collision::WorldResult result_;
  mutable std::int64_t checks_ = 0;
};

}  // namespace kvp::motion
