#pragma once
// Paths of the robots the kinematics tests use.

#include <string>

namespace kvp::kinematics::test {

inline std::string ur5Path() { return std::string(KVP_SHARED_DIR) + "/models/ur5/ur5_robot.urdf"; }
inline std::string yumiPath() { return std::string(KVP_SHARED_DIR) + "/models/yumi/yumi.urdf"; }
inline std::string dataPath(const std::string& name) { return std::string(KVP_KIN_DATA) + "/" + name; }

}  // namespace kvp::kinematics::test
