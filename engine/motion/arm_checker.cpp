#include "motion/arm_checker.h"

#include <cmath>

#include "core/error.h"

namespace kvp::motion {

ArmCollisionChecker::ArmCollisionChecker(const ArmBody& arm, const collision::CollisionWorld& world, double clearance)
    : arm_(arm), world_(world), clearance_(clearance) {
  if (!(clearance >= 0) || !std::isfinite(clearance)) throw ValidationError("collision clearance must be >= 0 m");
  for (const auto& part : arm.parts()) volumes_.emplace_back(part.volume);
}

bool ArmCollisionChecker::valid(const Eigen::VectorXd& q) const {
  ++checks_;
  arm_.partPoses(q, poses_, frames_);
  const auto request =
      collision::CollisionRequest::firstContact(clearance_ > 0 ? clearance_ : collision::kDefaultTolerance);
  for (std::size_t i = 0; i < volumes_.size(); ++i) {
    if (world_.collide(volumes_[i], poses_[i], request, result_)) return false;
  }
  return true;
}

std::vector<std::size_t> ArmCollisionChecker::contacts(const Eigen::VectorXd& q) const {
  arm_.partPoses(q, poses_, frames_);
  const auto request =
      collision::CollisionRequest::firstContact(clearance_ > 0 ? clearance_ : collision::kDefaultTolerance);
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < volumes_.size(); ++i)
    if (world_.collide(volumes_[i], poses_[i], request, result_)) out.push_back(i);
  return out;
}

}  // namespace kvp::motion
