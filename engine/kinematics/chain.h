#pragma once
// Chain: the serial path of joints from a base link to a tip link (plus an
// optional tool offset), flattened for fast FK and Jacobians. Manipulator: a
// named chain with a base pose in the world, as a scene declares it.
//
// Frames: chain FK gives the tool frame in the *base link* frame. The base
// need not be an ancestor of the tip, but the links between the base and the
// common ancestor must be connected by fixed joints only (e.g. UR5 "base").

#include <Eigen/Core>
#include <string>
#include <vector>

#include "kinematics/robot_model.h"

namespace kvp::kinematics {

using Jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic>;  // rows: linear (m/unit), angular (rad/unit)

class Chain {
 public:
  // @throws kvp::NotFoundError (unknown link), kvp::ValidationError (no path,
  //   or a moving joint between base and common ancestor), kvp::UnsupportedError
  //   (a mimic joint on the path).
  Chain(const RobotModel& model, std::string_view base_link, std::string_view tip_link,
        const Pose& tool = Pose::Identity());

  int dof() const { return static_cast<int>(segments_.size()); }
  const std::string& baseLink() const { return base_name_; }
  const std::string& tipLink() const { return tip_name_; }
  const Pose& tool() const { return tool_; }
  // Model joint index and model variable index of each chain joint, base to tip.
  const std::vector<int>& joints() const { return joints_; }
  const std::vector<int>& variables() const { return variables_; }
  const std::vector<std::string>& jointNames() const { return joint_names_; }
  const Eigen::VectorXd& lowerLimits() const { return lower_; }
  const Eigen::VectorXd& upperLimits() const { return upper_; }
  const Eigen::VectorXd& velocityLimits() const { return velocity_; }
  bool isPrismatic(int i) const { return segments_[static_cast<std::size_t>(i)].prismatic; }
  // Axis of chain joint i (unit, in its joint frame).
  const Vec3& jointAxis(int i) const { return segments_[static_cast<std::size_t>(i)].axis; }
  bool isContinuous(int i) const { return continuous_[static_cast<std::size_t>(i)]; }

  // The tool frame in the base link frame. @pre q.size() == dof() (unchecked;
  // use checkSize at boundaries).
  Pose fk(const Eigen::VectorXd& q) const;
  // FK and the geometric Jacobian (base frame, reference point = tool origin).
  void fkJacobian(const Eigen::VectorXd& q, Pose& tool_pose, Jacobian& jacobian) const;
  // Frame of each chain joint (before its motion) and the tool frame, in the base frame.
  void jointFrames(const Eigen::VectorXd& q, std::vector<Pose>& frames) const;

  // Frame of each chain joint *after* its motion (= its child link frame), in the base frame.
  void childFrames(const Eigen::VectorXd& q, std::vector<Pose>& frames) const;

  // @throws kvp::ValidationError on a wrong size or a non-finite value.
  void checkSize(const Eigen::VectorXd& q) const;
  // True if every value is within limits (± tolerance).
  bool withinLimits(const Eigen::VectorXd& q, double tolerance = 1e-9) const;
  // Chain values taken from / written into a full model configuration.
  Eigen::VectorXd fromModel(const Eigen::VectorXd& model_q) const;
  void toModel(const Eigen::VectorXd& q, Eigen::VectorXd& model_q) const;

 private:
  struct Segment {
    Vec3 axis;  // in the joint frame
    bool prismatic;
    Pose after;  // joint frame (after motion) to the next joint frame or the tool
  };
  std::string base_name_, tip_name_;
  Pose tool_;
  Pose prefix_;  // base link frame to the first joint frame (or to the tool if dof == 0)
  std::vector<Segment> segments_;
  std::vector<int> joints_, variables_;
  std::vector<std::string> joint_names_;
  std::vector<bool> continuous_;
  Eigen::VectorXd lower_, upper_, velocity_;
};

struct ManipulatorSpec {
  std::string name;
  std::string base_link;
  std::string tip_link;
  Pose tool = Pose::Identity();
};

struct Manipulator {
  Manipulator(const RobotModel& model, const ManipulatorSpec& spec, const Pose& base_pose = Pose::Identity())
      : name(spec.name), chain(model, spec.base_link, spec.tip_link, spec.tool), base_pose(base_pose) {}

  std::string name;
  Chain chain;
  Pose base_pose;  // the chain's base link frame in the world frame

  Pose toolInWorld(const Eigen::VectorXd& q) const { return base_pose * chain.fk(q); }
};

// The arms of a robot: every maximal run of revolute/continuous joints (each
// joint's child has exactly one moving child joint further on), from the
// parent link of its first joint to the child link of its last, ignoring runs
// of fewer than `min_dof` joints. Named "<robot>_<i>" in topological order.
// The UR5 gives one (base_link → wrist_3_link); the YuMi two 7-joint arms.
std::vector<ManipulatorSpec> detectManipulators(const RobotModel& model, int min_dof = 3);

}  // namespace kvp::kinematics
