#pragma once
// Forward kinematics of a whole robot tree. RobotData is the per-query half of
// the Model/Data split: one per thread or request, reused across calls.

#include <Eigen/Core>
#include <vector>

#include "kinematics/robot_model.h"

namespace kvp::kinematics {

struct RobotData {
  RobotData() = default;
  explicit RobotData(const RobotModel& model);

  std::vector<Pose> link_poses;  // link frame in the root link frame, by link index
  Eigen::VectorXd joint_values;  // by joint index (mimic joints resolved; 0 for fixed)
};

// Value of every joint (by joint index) for configuration q (by variable).
// @pre q.size() == model.variableCount() (checked: kvp::ValidationError).
void jointValues(const RobotModel& model, const Eigen::VectorXd& q, Eigen::VectorXd& out);

// Fills data.link_poses for configuration q (radians / metres, not checked
// against limits). @throws kvp::ValidationError on a wrongly sized q.
void forwardKinematics(const RobotModel& model, const Eigen::VectorXd& q, RobotData& data);

// The motion of one joint at `value` (rotation about or translation along its axis).
Pose jointMotion(const Joint& joint, double value);

}  // namespace kvp::kinematics
