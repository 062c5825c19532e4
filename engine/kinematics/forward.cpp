#include "kinematics/forward.h"

#include <Eigen/Geometry>
#include <string>

#include "core/error.h"

namespace kvp::kinematics {

RobotData::RobotData(const RobotModel& model)
    : link_poses(model.links().size(), Pose::Identity()),
      joint_values(Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model.joints().size()))) {}

Pose jointMotion(const Joint& joint, double value) {
  Pose m = Pose::Identity();
  switch (joint.type) {
    case JointType::kFixed: break;
    case JointType::kRevolute:
    case JointType::kContinuous: m.linear() = Eigen::AngleAxisd(value, joint.axis).toRotationMatrix(); break;
    case JointType::kPrismatic: m.translation() = joint.axis * value; break;
  }
  return m;
}

void jointValues(const RobotModel& model, const Eigen::VectorXd& q, Eigen::VectorXd& out) {
  if (q.size() != model.variableCount()) {
    throw ValidationError("robot '" + model.name() + "' has " + std::to_string(model.variableCount()) +
                          " joint variables, got " + std::to_string(q.size()) + " values");
  }
  const auto& joints = model.joints();
  out.resize(static_cast<Eigen::Index>(joints.size()));
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const Joint& j = joints[i];
    if (j.variable >= 0) {
      out[static_cast<Eigen::Index>(i)] = q[j.variable];
      continue;
    }
    if (j.mimic_joint < 0) {
      out[static_cast<Eigen::Index>(i)] = 0.0;
      continue;
    }
    // Follow the mimic chain to an actuated joint (checked acyclic at load).
    double mult = 1.0, offset = 0.0;
    const Joint* k = &j;
    while (k->mimic_joint >= 0) {
      offset += mult * k->mimic_offset;
      mult *= k->mimic_multiplier;
      k = &joints[static_cast<std::size_t>(k->mimic_joint)];
    }
    out[static_cast<Eigen::Index>(i)] = mult * q[k->variable] + offset;
  }
}

void forwardKinematics(const RobotModel& model, const Eigen::VectorXd& q, RobotData& data) {
  const auto& joints = model.joints();
  data.link_poses.resize(model.links().size());
  jointValues(model, q, data.joint_values);
  data.link_poses[0] = Pose::Identity();
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const Joint& j = joints[i];
    Pose& child = data.link_poses[static_cast<std::size_t>(j.child_link)];
    child = data.link_poses[static_cast<std::size_t>(j.parent_link)] * j.origin;
    if (j.moves()) child = child * jointMotion(j, data.joint_values[static_cast<Eigen::Index>(i)]);
  }
}

}  // namespace kvp::kinematics
