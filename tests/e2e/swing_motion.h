#pragma once
// A plan-time motion for execution tests that need no planner: the
// manipulator's first joint swings by `delta` from home, the gripper closes,
// and the arm swings back home.

#include <Eigen/Core>
#include <string>

#include "kvp/scene.h"
#include "kvp/session.h"

namespace kvp::e2e {

inline ActionMotion swingMotion(const Scene& scene, const std::string& manipulator, double delta) {
  auto found = scene.findManipulator(manipulator);
  const RobotDecl& r = scene.robots()[static_cast<std::size_t>(found->first)];
  const kinematics::Manipulator m = makeManipulator(r, r.manipulators[static_cast<std::size_t>(found->second)]);
  ActionMotion a;
  a.manipulator = manipulator;
  a.robot = r.name;
  a.joint_names = m.chain.jointNames();
  const Eigen::VectorXd home = m.chain.fromModel(r.home_q);
  Eigen::VectorXd out = home;
  out[0] += delta;
  a.segments = {{MotionSegment::Kind::kMove, {home, out}, false},
                {MotionSegment::Kind::kGripper, {}, true},
                {MotionSegment::Kind::kMove, {out, home}, false}};
  return a;
}

}  // namespace kvp::e2e
