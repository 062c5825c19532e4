#include "motion/arm_body.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "kinematics/forward.h"

namespace kvp::motion {

namespace {

// Σ of the lengths the tree can put between link `from` (exclusive of its own
// parent joint) and link `to` below it: joint origin offsets plus the largest
// travel of prismatic joints. Configuration independent.
double pathLength(const RobotModel& model, int from, int to) {
  double sum = 0.0;
  for (int l = to; l != from && l >= 0;) {
    const auto& j = model.joint(model.link(l).parent_joint);
    sum += j.origin.translation().norm();
    if (j.type == kinematics::JointType::kPrismatic)
      sum += std::max(std::abs(j.limits.lower), std::abs(j.limits.upper));
    l = j.parent_link;
  }
  return sum;
}

std::vector<Vec3> containingPoints(const geometry::ConvexSet& set, int max_vertices) {
  std::vector<Vec3> all;
  for (const auto& b : set.bodies) all.insert(all.end(), b.points().begin(), b.points().end());
  if (all.size() < 4) return all;
  const auto hull = geometry::ConvexBody::hull(all, true);
  if (max_vertices <= 0 || !hull.hasFaces()) return hull.points();
  return hull.simplified(std::max(4, max_vertices)).points();
}

}  // namespace

ArmBody::ArmBody(const RobotModel& model, const Manipulator& arm, const Eigen::VectorXd& rest,
                 const geometry::ConvexSet& attached, const ArmBodyOptions& options)
    : chain_(arm.chain), base_pose_(arm.base_pose) {
  if (!base_pose_.matrix().allFinite())
    throw ValidationError("manipulator '" + arm.name + "': base pose is not finite");
  if (rest.size() != model.variableCount() || !rest.allFinite()) {
    throw ValidationError("manipulator '" + arm.name + "': rest configuration needs " +
                          std::to_string(model.variableCount()) + " finite values, got " + std::to_string(rest.size()));
  }
  kinematics::RobotData data(model);
  kinematics::forwardKinematics(model, rest, data);
  rest_chain_ = chain_.fromModel(rest);
  // The chain base in the root frame, at rest (fixed joints only lie between them).
  const Pose base_in_root = data.link_poses[static_cast<std::size_t>(model.findLink(chain_.baseLink()))];
  const auto& chain_joints = chain_.joints();
  auto childOf = [&](int k) { return model.joint(chain_joints[static_cast<std::size_t>(k)]).child_link; };
  auto addPart = [&](std::string name, int link, int k, const Pose& link_to_part, const geometry::ConvexSet& volume,
                     int parent_link) {
    Part part;
    part.name = std::move(name);
    part.link = link;
    part.last_joint = k;
    const auto& child_pose = data.link_poses[static_cast<std::size_t>(childOf(k))];
    part.offset = child_pose.inverse() * data.link_poses[static_cast<std::size_t>(link)] * link_to_part;
    part.volume = volume;
    part.parent_link = parent_link;
    part.points = containingPoints(volume, options.max_part_vertices);
    double radius = 0.0;
    for (const auto& p : part.points) radius = std::max(radius, p.norm());
    for (int j = 0; j <= k; ++j) {
      const double r = pathLength(model, childOf(j), link) + link_to_part.translation().norm() + radius;
      part.reach.push_back(r);
      max_reach_ = std::max(max_reach_, r);
    }
    parts_.push_back(std::move(part));
  };
  for (std::size_t l = 0; l < model.links().size(); ++l) {
    const auto& link = model.links()[l];
    if (link.volume.bodies.empty()) continue;
    int k = -1;
    for (int j = chain_.dof() - 1; j >= 0 && k < 0; --j)
      if (model.isAncestor(childOf(j), static_cast<int>(l))) k = j;
    if (k < 0) {  // not moved by this manipulator
      const int pj = link.parent_joint;
      static_parts_.push_back({link.name, static_cast<int>(l), pj < 0 ? -1 : model.joint(pj).parent_link,
                               base_pose_ * base_in_root.inverse() * data.link_poses[l], link.volume});
      continue;
    }
    addPart(link.name, static_cast<int>(l), k, Pose::Identity(), link.volume,
            model.joint(link.parent_joint).parent_link);
  }
  if (!attached.bodies.empty()) {
    if (chain_.dof() == 0) throw ValidationError("manipulator '" + arm.name + "' has no joints to carry an object");
    const int tip = model.findLink(chain_.tipLink());
    addPart("attached", tip, chain_.dof() - 1, chain_.tool(), attached, tip);
  }
}

void ArmBody::partPoses(const Eigen::VectorXd& q, std::vector<Pose>& poses, std::vector<Pose>& frames) const {
  chain_.childFrames(q, frames);
  poses.resize(parts_.size());
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    const Part& p = parts_[i];
    poses[i] = base_pose_ * frames[static_cast<std::size_t>(p.last_joint)] * p.offset;
  }
}

double ArmBody::chordError(std::size_t index, const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  const Part& p = parts_[index];
  double bound = 0.0;
  for (int i = 0; i <= p.last_joint; ++i) {
    const double di = std::abs(b[i] - a[i]);
    if (di == 0.0) continue;
    for (int j = 0; j <= p.last_joint; ++j) {
      const double dj = std::abs(b[j] - a[j]);
      if (dj == 0.0) continue;
      const bool pi = chain_.isPrismatic(i), pj = chain_.isPrismatic(j);
      double c = 0.0;
      if (!pi && !pj) {
        c = p.reach[static_cast<std::size_t>(std::max(i, j))];
      } else if (pi != pj) {
        const int rev = pi ? j : i, pri = pi ? i : j;
        c = rev < pri ? 1.0 : 0.0;
      }
      bound += di * dj * c;
    }
  }
  return bound / 8.0;
}

}  // namespace kvp::motion
