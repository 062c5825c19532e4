#pragma once
// ArmBody: the parts of a robot that a manipulator's joints move — every link
// below the chain's first joint that has a collision volume, plus an object
// held at the tool — with what paths, swept volumes and collision checks need
// from them: world poses for chain configurations, and distance bounds for
// the swept-volume error estimate (docs/robots.md).
//
// Joints of the robot outside the chain (grippers, the other arm) stay at the
// `rest` configuration given at construction.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "kinematics/chain.h"
#include "kinematics/robot_model.h"

namespace kvp::motion {

using geometry::Pose;
using geometry::Vec3;
using kinematics::Chain;
using kinematics::Manipulator;
using kinematics::RobotModel;

struct ArmBodyOptions {
  // Each part's points are simplified to a containing hull of at most this
  // many vertices (geometry::ConvexBody::simplified); 0 keeps every vertex.
  int max_part_vertices = 32;
};

class ArmBody {
 public:
  struct Part {
    std::string name;            // link name, or "attached"
    int link = -1;               // model link index, -1 for the attached object
    int last_joint = -1;         // the most distal chain joint that moves it
    Pose offset;                 // part frame in that joint's child frame (constant)
    geometry::ConvexSet volume;  // in the part frame (as given)
    std::vector<Vec3> points;    // one containing hull of the whole part, in the part frame
    int parent_link = -1;        // the link it hangs from (the tip link for the attached object)
    // reach[j]: upper bound of |x - o_j| over the part's points x and joint
    // j's axis point o_j, for every configuration (j <= last_joint).
    std::vector<double> reach;
  };

  // `rest`: a full model configuration (model.variableCount() values);
  // `attached`: an object held at the tool frame (tool-frame coordinates).
  // @throws kvp::ValidationError (sizes, non-finite values).
  ArmBody(const RobotModel& model, const Manipulator& arm, const Eigen::VectorXd& rest,
          const geometry::ConvexSet& attached = {}, const ArmBodyOptions& options = {});

  // A link of the robot with a volume that this manipulator does not move
  // (the torso, the other arm at its rest configuration), in the world frame.
  struct StaticPart {
    std::string name;
    int link = -1;
    int parent_link = -1;
    Pose pose;
    geometry::ConvexSet volume;
  };

  const Chain& chain() const { return chain_; }
  const std::vector<StaticPart>& staticParts() const { return static_parts_; }
  // The chain's values in the rest configuration.
  const Eigen::VectorXd& restChain() const { return rest_chain_; }
  const std::vector<Part>& parts() const { return parts_; }
  // The chain base frame in the world (the manipulator's base pose).
  const Pose& basePose() const { return base_pose_; }

  // World pose of every part at chain configuration q. `frames` is scratch.
  void partPoses(const Eigen::VectorXd& q, std::vector<Pose>& poses, std::vector<Pose>& frames) const;

  // Upper bound (m) on how far any point of part `p` strays from the straight
  // segment between its positions at a and b while q moves linearly from a to
  // b: max|x''|/8 with |x''| <= Σ_ij |Δq_i||Δq_j| reach[max(i,j)] (revolute
  // pairs; 1 for a revolute above a prismatic joint).
  double chordError(std::size_t p, const Eigen::VectorXd& a, const Eigen::VectorXd& b) const;
  // The largest reach of any part from the first joint (m): how far a point
  // can move per radian of joint motion.
  double maxReach() const { return max_reach_; }

 private:
  Chain chain_;
  Pose base_pose_;
  std::vector<Part> parts_;
  std::vector<StaticPart> static_parts_;
  Eigen::VectorXd rest_chain_;
  double max_reach_ = 0.0;
};

}  // namespace kvp::motion
