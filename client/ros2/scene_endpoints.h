#pragma once
// The ROS 2 endpoints of a scene's robots (kvp::RobotDecl::ros2, docs/ros2.md):
// what kvp-server reaches in its ros2 DDS profile, and what a fake ROS 2
// robot serves.

#include <vector>

#include "kvp/scene.h"
#include "ros2/ros2.h"

namespace kvp::ros2 {

// One per scene robot; a robot whose name ROS 2 cannot take (so no default
// namespace) and whose scene entry names none is left out.
std::vector<RobotEndpoints> sceneEndpoints(const Scene& scene);

}  // namespace kvp::ros2
