#pragma once
// Internal to engine/kvp (see session_geometry.h): the geometric work behind
// the externs, for one plan (or check), over a prepared Geometry whose caches
// it fills. Times go to that plan's registry.
//
// What is computed, once per (manipulator, location) and cached for the
// session's life (and kept by Session::update when the static scene is
// unchanged):
//   visit(r, l)  grasp candidates at l for the scene's first object type, IK
//                at grasp, approach and retreat (solveGrasps), and the path
//                home -> approach -> grasp -> retreat, free of the static
//                world: first as one swept volume (exact, continuous), else
//                leg by leg with dense checks, the first leg replanned by
//                OMPL when its straight line is blocked. Its swept volume
//                SV(r, l) and the arm's volume parked at the retreat pose.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/timing.h"
#include "kvp/scene.h"
#include "kvp/session_geometry.h"
#include "motion/swept_volume.h"

namespace kvp::detail {

class Geometer {
 public:
  // `timing` may be null.
  Geometer(const Scene& scene, const Geometry& g, TimingRegistry* timing);

  // What visiting location `location` takes for arm `arm` (cached).
  std::shared_ptr<const Visit> visit(int arm, int location);

  // Does arm r's motion between home and x miss arm s parked at y? (cached)
  bool handsClear(int r, int x, int s, int y);

  // Does `sensor`'s view cone meet the object type's volume at `what` (a
  // location, or an object of the scene at its pose)? (cached)
  bool inView(const std::string& what, int sensor);

  // The arm's volume at a parking place (home or a visited location), or
  // nullptr if it cannot be there. `keep` holds the visit it points into.
  const collision::CollisionVolume* parkedVolume(int arm, int location, std::shared_ptr<const Visit>& keep);

  // handsClear answers taken from the cache so far.
  std::int64_t hits() const { return hits_; }

 private:
  bool computeHandsClear(int r, int x, int s, int y);
  bool sweptFree(const Arm& arm, const motion::JointPath& path, motion::SweptVolume& sv);
  bool legFree(const Arm& arm, const Eigen::VectorXd& a, const Eigen::VectorXd& b);
  Visit computeVisit(int ai, int li);
  std::vector<kinematics::GraspSolution> graspSolutions(const Arm& arm, int li);
  bool graspFree(const Arm& arm, const kinematics::GraspSolution& s);
  bool graspPath(const Arm& arm, const kinematics::GraspSolution& s, bool rack, motion::JointPath& path,
                 motion::SweptVolume& sv, std::string& reason);
  bool homeLeg(const Arm& arm, const Eigen::VectorXd& in, motion::JointPath& leg, std::string& reason);

  const Scene& scene_;
  const Geometry& g_;
  TimingRegistry scratch_;
  TimingRegistry& timing_;
  std::int64_t hits_ = 0;
};

}  // namespace kvp::detail
