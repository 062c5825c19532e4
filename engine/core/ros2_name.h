#pragma once
// ROS 2 names (topics, services, actions, namespaces) as ROS 2 defines them:
// tokens of letters, digits and underscores, not starting with a digit,
// joined by single '/'; no trailing '/', no "__". A name is absolute when it
// starts with '/', else relative to a namespace. Scenes name how each robot
// is reached in the ros2 DDS profile with them (docs/ros2.md); client/ros2
// maps them to DDS topic names.

#include <optional>
#include <string>

namespace kvp {

// What is wrong with `name` as a ROS 2 name, or nullopt when nothing is.
// With `absolute`, it must also start with '/'.
std::optional<std::string> ros2NameProblem(const std::string& name, bool absolute = false);

// `name` resolved in namespace `ns` (absolute): a relative name goes under
// it, an absolute one stays ("/left" + "joint_states" -> "/left/joint_states";
// "/" + "a" -> "/a"). Both are expected to be valid (ros2NameProblem).
std::string ros2Resolve(const std::string& ns, const std::string& name);

}  // namespace kvp
