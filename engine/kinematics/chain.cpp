#include "kinematics/chain.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace kvp::kinematics {

namespace {

// Link path from `from` up to the root: from, parent(from), ..., root.
std::vector<int> pathToRoot(const RobotModel& model, int from) {
  std::vector<int> path;
  for (int l = from; l >= 0;) {
    path.push_back(l);
    const int pj = model.link(l).parent_joint;
    l = pj < 0 ? -1 : model.joint(pj).parent_link;
  }
  return path;
}

}  // namespace

Chain::Chain(const RobotModel& model, std::string_view base_link, std::string_view tip_link, const Pose& tool)
    : base_name_(base_link), tip_name_(tip_link), tool_(tool) {
  if (!tool.matrix().allFinite()) throw ValidationError("chain tool offset is not finite");
  const int base = model.findLink(base_link);
  const int tip = model.findLink(tip_link);
  const auto up_base = pathToRoot(model, base);
  const auto up_tip = pathToRoot(model, tip);
  // Common ancestor: the first link on the base's path that is also on the tip's.
  int common = -1;
  for (int l : up_base) {
    if (std::find(up_tip.begin(), up_tip.end(), l) != up_tip.end()) {
      common = l;
      break;
    }
  }
  KVP_ASSERT(common >= 0, "links of one tree have a common ancestor");
  // Base frame in the common ancestor's frame: fixed joints only.
  Pose base_in_common = Pose::Identity();
  for (int l : up_base) {
    if (l == common) break;
    const Joint& j = model.joint(model.link(l).parent_joint);
    if (j.moves()) {
      throw ValidationError("chain base '" + base_name_ + "' is not a parent of tip '" + tip_name_ + "': joint '" +
                            j.name + "' between them moves the base");
    }
    base_in_common = j.origin * base_in_common;
  }
  // Joints from the common ancestor down to the tip.
  std::vector<int> down;
  for (int l : up_tip) {
    if (l == common) break;
    down.push_back(model.link(l).parent_joint);
  }
  std::reverse(down.begin(), down.end());

  Pose acc = base_in_common.inverse();
  bool first = true;
  for (int ji : down) {
    const Joint& j = model.joint(ji);
    acc = acc * j.origin;
    if (!j.moves()) continue;
    if (j.mimic_joint >= 0) {
      throw UnsupportedError("chain '" + base_name_ + "' -> '" + tip_name_ + "' passes mimic joint '" + j.name + "'");
    }
    if (first) {
      prefix_ = acc;
      first = false;
    } else {
      segments_.back().after = acc;
    }
    segments_.push_back({j.axis, j.type == JointType::kPrismatic, Pose::Identity()});
    joints_.push_back(ji);
    variables_.push_back(j.variable);
    joint_names_.push_back(j.name);
    continuous_.push_back(j.type == JointType::kContinuous);
    acc = Pose::Identity();
  }
  acc = acc * tool_;
  if (first) {
    prefix_ = acc;
  } else {
    segments_.back().after = acc;
  }
  const auto n = static_cast<Eigen::Index>(segments_.size());
  lower_.resize(n);
  upper_.resize(n);
  velocity_.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& lim = model.joint(joints_[static_cast<std::size_t>(i)]).limits;
    lower_[i] = lim.lower;
    upper_[i] = lim.upper;
    velocity_[i] = lim.velocity;
  }
}

namespace {

inline void applyMotion(Pose& t, const Vec3& axis, bool prismatic, double value) {
  if (prismatic) {
    t.translation() += t.linear() * (axis * value);
  } else {
    t.linear() = t.linear() * Eigen::AngleAxisd(value, axis).toRotationMatrix();
  }
}

}  // namespace

Pose Chain::fk(const Eigen::VectorXd& q) const {
  Pose t = prefix_;
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const Segment& s = segments_[i];
    applyMotion(t, s.axis, s.prismatic, q[static_cast<Eigen::Index>(i)]);
    t = t * s.after;
  }
  return t;
}

void Chain::fkJacobian(const Eigen::VectorXd& q, Pose& tool_pose, Jacobian& jacobian) const {
  const auto n = static_cast<Eigen::Index>(segments_.size());
  jacobian.resize(6, n);
  // Joint axes and origins first, then the tool point they act on.
  Eigen::Matrix<double, 3, Eigen::Dynamic> axes(3, n), origins(3, n);
  Pose t = prefix_;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Segment& s = segments_[static_cast<std::size_t>(i)];
    axes.col(i) = t.linear() * s.axis;
    origins.col(i) = t.translation();
    applyMotion(t, s.axis, s.prismatic, q[i]);
    t = t * s.after;
  }
  tool_pose = t;
  const Vec3 p = t.translation();
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec3 a = axes.col(i);
    if (segments_[static_cast<std::size_t>(i)].prismatic) {
      jacobian.col(i) << a, Vec3::Zero();
    } else {
      jacobian.col(i) << a.cross(p - origins.col(i)), a;
    }
  }
}

void Chain::jointFrames(const Eigen::VectorXd& q, std::vector<Pose>& frames) const {
  frames.resize(segments_.size() + 1);
  Pose t = prefix_;
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    frames[i] = t;
    const Segment& s = segments_[i];
    applyMotion(t, s.axis, s.prismatic, q[static_cast<Eigen::Index>(i)]);
    t = t * s.after;
  }
  frames.back() = t;
}

void Chain::childFrames(const Eigen::VectorXd& q, std::vector<Pose>& frames) const {
  frames.resize(segments_.size());
  Pose t = prefix_;
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const Segment& s = segments_[i];
    applyMotion(t, s.axis, s.prismatic, q[static_cast<Eigen::Index>(i)]);
    frames[i] = t;
    t = t * s.after;
  }
}

void Chain::checkSize(const Eigen::VectorXd& q) const {
  if (q.size() != dof()) {
    throw ValidationError("chain '" + base_name_ + "' -> '" + tip_name_ + "' has " + std::to_string(dof()) +
                          " joints, got " + std::to_string(q.size()) + " values");
  }
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    if (!std::isfinite(q[i])) {
      throw ValidationError("joint '" + joint_names_[static_cast<std::size_t>(i)] + "': value is not finite");
    }
  }
}

bool Chain::withinLimits(const Eigen::VectorXd& q, double tolerance) const {
  return ((q.array() >= lower_.array() - tolerance) && (q.array() <= upper_.array() + tolerance)).all();
}

Eigen::VectorXd Chain::fromModel(const Eigen::VectorXd& model_q) const {
  Eigen::VectorXd q(dof());
  for (std::size_t i = 0; i < variables_.size(); ++i) q[static_cast<Eigen::Index>(i)] = model_q[variables_[i]];
  return q;
}

void Chain::toModel(const Eigen::VectorXd& q, Eigen::VectorXd& model_q) const {
  for (std::size_t i = 0; i < variables_.size(); ++i) model_q[variables_[i]] = q[static_cast<Eigen::Index>(i)];
}

std::vector<ManipulatorSpec> detectManipulators(const RobotModel& model, int min_dof) {
  // Moving joints reachable from `link` through fixed joints only.
  auto movingBelow = [&](int link) {
    std::vector<int> found, stack{link};
    while (!stack.empty()) {
      const int l = stack.back();
      stack.pop_back();
      for (int ji : model.link(l).child_joints) {
        const Joint& j = model.joint(ji);
        if (j.moves()) {
          found.push_back(ji);
        } else {
          stack.push_back(j.child_link);
        }
      }
    }
    std::sort(found.begin(), found.end());
    return found;
  };
  auto isRevolute = [&](int ji) {
    const Joint& j = model.joint(ji);
    return (j.type == JointType::kRevolute || j.type == JointType::kContinuous) && j.mimic_joint < 0;
  };
  auto next = [&](int ji) {
    const auto below = movingBelow(model.joint(ji).child_link);
    return below.size() == 1 && isRevolute(below[0]) ? below[0] : -1;
  };
  std::vector<bool> continued(model.joints().size(), false);
  for (std::size_t ji = 0; ji < model.joints().size(); ++ji) {
    if (!isRevolute(static_cast<int>(ji))) continue;
    const int n = next(static_cast<int>(ji));
    if (n >= 0) continued[static_cast<std::size_t>(n)] = true;
  }
  std::vector<ManipulatorSpec> out;
  for (std::size_t ji = 0; ji < model.joints().size(); ++ji) {
    if (!isRevolute(static_cast<int>(ji)) || continued[ji]) continue;
    int last = static_cast<int>(ji), count = 1;
    for (int n = next(last); n >= 0; n = next(last)) {
      last = n;
      ++count;
    }
    if (count < min_dof) continue;
    ManipulatorSpec spec;
    spec.name = model.name() + "_" + std::to_string(out.size());
    spec.base_link = model.link(model.joint(static_cast<int>(ji)).parent_link).name;
    spec.tip_link = model.link(model.joint(last).child_link).name;
    out.push_back(spec);
  }
  return out;
}

}  // namespace kvp::kinematics
