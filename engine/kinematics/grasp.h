#pragma once
// Grasp candidates around an object's vertical axis (the KVP paper: side
// grasps every 30°), each with an approach (pre-grasp) and a retreat
// (post-grasp) pose, and IK over the candidates.
//
// Frames: the object pose and every returned pose are in the frame the
// caller chooses (normally the manipulator's base frame: pass
// base_pose.inverse() * object_in_world). The tool frame convention: the
// tool's `approach_axis` points from the gripper towards the object, the
// tool's `closing_axis` is kept horizontal (parallel to the table).

#include <Eigen/Core>
#include <vector>

#include "kinematics/ik.h"

namespace kvp::kinematics {

struct GraspOptions {
  double height = 0.0;                 // m, grasp point above the object origin (along its z)
  double standoff = 0.0;               // m, tool origin's distance from the object axis at the grasp
  double approach_distance = 0.10;     // m, pre-grasp: backed off along the approach axis
  double retreat_distance = 0.10;      // m, post-grasp: lifted along the object's z
  double step = M_PI / 6.0;            // rad, 30° between candidates
  Vec3 approach_axis = Vec3::UnitZ();  // in the tool frame
  Vec3 closing_axis = Vec3::UnitY();   // in the tool frame, orthogonal to approach_axis
};

struct GraspCandidate {
  double angle = 0.0;  // rad, about the object's z axis, 0 = from the object's -x side
  Pose grasp = Pose::Identity();
  Pose approach = Pose::Identity();
  Pose retreat = Pose::Identity();
};

// Candidates at angles 0, step, 2·step, ... < 2π.
// @throws kvp::ValidationError on a non-positive step, negative distances,
//   or axes that are not orthogonal non-zero vectors.
std::vector<GraspCandidate> graspCandidates(const Pose& object, const GraspOptions& options = {});

struct GraspSolution {
  int candidate = -1;        // index into the candidates
  Eigen::VectorXd grasp;     // joint values at the grasp pose
  Eigen::VectorXd approach;  // at the approach pose (nearest to `grasp`)
  Eigen::VectorXd retreat;   // at the retreat pose (nearest to `grasp`)
  double distance = 0.0;     // |grasp - reference| (joint space, Euclidean)
};

// For each candidate, IK at the grasp, approach and retreat poses (all three
// must be reachable within limits); the feasible ones, nearest to
// `reference` first (ties broken by candidate index).
std::vector<GraspSolution> solveGrasps(const IkSolver& solver, const std::vector<GraspCandidate>& candidates,
                                       const Eigen::VectorXd& reference, const IkOptions& options = {});

}  // namespace kvp::kinematics
