#include "ros2/scene_endpoints.h"

namespace kvp::ros2 {

std::vector<RobotEndpoints> sceneEndpoints(const Scene& scene) {
  std::vector<RobotEndpoints> out;
  for (const RobotDecl& r : scene.robots()) {
    if (r.ros2.joint_states.empty()) continue;  // no ROS 2 names
    RobotEndpoints e;
    e.robot = r.name;
    e.joint_states = r.ros2.joint_states;
    e.trajectory_controller = r.ros2.trajectory_controller;
    e.gripper_action = r.ros2.gripper_action;
    e.gripper_topic = r.ros2.gripper_topic;
    e.gripper_open = r.ros2.gripper_open;
    e.gripper_closed = r.ros2.gripper_closed;
    e.gripper_max_effort = r.ros2.gripper_max_effort;
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace kvp::ros2
