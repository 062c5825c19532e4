#include "motion/arm_checker.h"

#include <array>
#include <cmath>

#include "core/error.h"

namespace kvp::motion {

ArmCollisionChecker::ArmCollisionChecker(const ArmBody& arm, const collision::CollisionWorld& world, double clearance,
                                         bool self_collision, bool prune)
    : arm_(arm), world_(world), clearance_(clearance) {
  if (!(clearance >= 0) || !std::isfinite(clearance)) throw ValidationError("collision clearance must be >= 0 m");
  const auto& parts = arm.parts();
  for (const auto& part : parts) volumes_.emplace_back(part.volume);
  if (!self_collision) return;
  // Self-collision uses each part's containing simplified hull (ArmBody::Part::points):
  // conservative, and GJK on ~30 vertices instead of hundreds.
  for (const auto& part : parts) {
    self_volumes_.emplace_back(part.points.size() >= 4
                                   ? collision::CollisionVolume(geometry::ConvexBody::supportOnly(part.points))
                                   : collision::CollisionVolume(part.volume));
  }
  const auto& statics = arm.staticParts();
  for (const auto& s : statics) static_volumes_.emplace_back(s.volume);
  // Candidate pairs, minus adjacent ones and those touching at rest.
  std::vector<Pose> rest, frames;
  arm.partPoses(arm.restChain(), rest, frames);
  auto adjacent = [](int link_a, int parent_a, int link_b, int parent_b) {
    return link_a == link_b || parent_a == link_b || parent_b == link_a;
  };
  const auto contact = collision::CollisionRequest::firstContact();
  collision::CollisionResult r;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    for (std::size_t j = i + 1; j < parts.size(); ++j) {
      if (adjacent(parts[i].link, parts[i].parent_link, parts[j].link, parts[j].parent_link)) continue;
      if (collision::collide(self_volumes_[i], rest[i], self_volumes_[j], rest[j], contact, r)) continue;
      if (prune && provenApart(i, j)) {
        ++pruned_;
        continue;
      }
      pairs_.emplace_back(i, j);
    }
    for (std::size_t s = 0; s < statics.size(); ++s) {
      if (adjacent(parts[i].link, parts[i].parent_link, statics[s].link, statics[s].parent_link)) continue;
      if (collision::collide(self_volumes_[i], rest[i], static_volumes_[s], statics[s].pose, contact, r)) continue;
      if (prune && provenApart(i, kStatic + s)) {
        ++pruned_;
        continue;
      }
      pairs_.emplace_back(i, kStatic + s);
    }
  }
}

bool ArmCollisionChecker::provenApart(std::size_t a, std::size_t b) const {
  const auto& parts = arm_.parts();
  const auto& chain = arm_.chain();
  const bool is_static = b >= kStatic;
  // C: the part that the varied joints move relative to the other one.
  std::size_t c = a;
  int first = 0;  // first chain joint between the two
  if (!is_static) {
    if (parts[b].last_joint > parts[a].last_joint) c = b;
    first = std::min(parts[a].last_joint, parts[b].last_joint) + 1;
  }
  const int last = parts[c].last_joint;
  const int dims = last - first + 1;
  if (dims > kMaxProofJoints) return false;
  std::vector<Pose> poses, frames;
  auto distanceAt = [&](const Eigen::VectorXd& q) {
    arm_.partPoses(q, poses, frames);
    if (is_static) {
      const std::size_t s = b - kStatic;
      return collision::distance(self_volumes_[c], poses[c], static_volumes_[s], arm_.staticParts()[s].pose);
    }
    const std::size_t other = c == a ? b : a;
    return collision::distance(self_volumes_[c], poses[c], self_volumes_[other], poses[other]);
  };
  Eigen::VectorXd q = arm_.restChain();
  if (dims <= 0) return distanceAt(q) > 0.0;  // rigidly joined: apart at rest means apart always
  // Branch and bound over the joints' box: a point of C moves at most
  // Σ reach_i |Δq_i| relative to the other part, so distance(centre) minus
  // that bound is a lower bound of the distance over the box.
  struct Box {
    std::array<double, kMaxProofJoints> centre, half;
  };
  std::array<double, kMaxProofJoints> rate{};
  Box box0{};
  for (int d = 0; d < dims; ++d) {
    const int j = first + d;
    double lo = chain.lowerLimits()[j], hi = chain.upperLimits()[j];
    if (!chain.isPrismatic(j) && !(hi - lo <= 2 * M_PI)) {  // a full turn covers every pose
      lo = -M_PI;
      hi = M_PI;
    }
    box0.centre[static_cast<std::size_t>(d)] = 0.5 * (lo + hi);
    box0.half[static_cast<std::size_t>(d)] = 0.5 * (hi - lo);
    rate[static_cast<std::size_t>(d)] = chain.isPrismatic(j) ? 1.0 : parts[c].reach[static_cast<std::size_t>(j)];
  }
  std::vector<Box> stack{box0};
  for (int evaluations = 0; !stack.empty(); ++evaluations) {
    if (evaluations >= kProofBudget) return false;
    const Box box = stack.back();
    stack.pop_back();
    double bound = 0.0;
    int widest = 0;
    for (int d = 0; d < dims; ++d) {
      const auto k = static_cast<std::size_t>(d);
      q[first + d] = box.centre[k];
      bound += rate[k] * box.half[k];
      if (rate[k] * box.half[k] > rate[static_cast<std::size_t>(widest)] * box.half[static_cast<std::size_t>(widest)]) {
        widest = d;
      }
    }
    const double dist = distanceAt(q);
    if (dist <= 1e-9) return false;     // they touch at a reachable configuration
    if (dist > bound + 1e-9) continue;  // the whole box is apart
    for (const double side : {-0.5, 0.5}) {
      Box half = box;
      const auto k = static_cast<std::size_t>(widest);
      half.half[k] = 0.5 * box.half[k];
      half.centre[k] = box.centre[k] + side * box.half[k];
      stack.push_back(half);
    }
  }
  return true;
}

namespace {

// A box containing `box` moved by `pose`.
geometry::Aabb movedBox(const geometry::Aabb& box, const Pose& pose) {
  geometry::Aabb out;
  if (box.empty()) return out;
  const Vec3 c = pose * (0.5 * (box.min + box.max));
  const Vec3 h = pose.linear().cwiseAbs() * (0.5 * (box.max - box.min));
  out.min = c - h;
  out.max = c + h;
  return out;
}

}  // namespace

bool ArmCollisionChecker::selfCollides(const std::vector<Pose>& poses) const {
  if (pairs_.empty()) return false;
  const auto contact = collision::CollisionRequest::firstContact();
  const auto& statics = arm_.staticParts();
  boxes_.resize(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) boxes_[i] = movedBox(self_volumes_[i].aabb(), poses[i]);
  static_boxes_.resize(statics.size());
  for (std::size_t s = 0; s < statics.size(); ++s)
    static_boxes_[s] = movedBox(static_volumes_[s].aabb(), statics[s].pose);
  for (const auto& [a, b] : pairs_) {
    const geometry::Aabb& other = b >= kStatic ? static_boxes_[b - kStatic] : boxes_[b];
    if (!boxes_[a].overlaps(other)) continue;
    const bool hit = b >= kStatic ? collision::collide(self_volumes_[a], poses[a], static_volumes_[b - kStatic],
                                                       statics[b - kStatic].pose, contact, pair_result_)
                                  : collision::collide(self_volumes_[a], poses[a], self_volumes_[b], poses[b], contact,
                                                       pair_result_);
    if (hit) return true;
  }
  return false;
}

bool ArmCollisionChecker::valid(const Eigen::VectorXd& q) const {
  ++checks_;
  arm_.partPoses(q, poses_, frames_);
  const auto request =
      collision::CollisionRequest::firstContact(clearance_ > 0 ? clearance_ : collision::kDefaultTolerance);
  for (std::size_t i = 0; i < volumes_.size(); ++i) {
    if (world_.collide(volumes_[i], poses_[i], request, result_)) return false;
  }
  return !selfCollides(poses_);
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
