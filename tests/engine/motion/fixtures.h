#pragma once
// The UR5 with link volumes (one hull per mesh: cheap to load), shared by the motion tests.

#include <string>

#include "kinematics/link_volume.h"
#include "kinematics/robot_model.h"

namespace kvp::motion::test {

inline const kinematics::RobotModel& ur5WithVolumes() {
  static const kinematics::RobotModel model = [] {
    kinematics::UrdfOptions o;
    kinematics::LinkVolumeOptions vo;
    vo.mesh_loader = kinematics::hullMeshLoader();
    o.volume_builder = kinematics::makeVolumeBuilder(vo);
    return kinematics::RobotModel::fromUrdfFile(std::string(KVP_SHARED_DIR) + "/models/ur5/ur5_robot.urdf", o);
  }();
  return model;
}

}  // namespace kvp::motion::test
