#pragma once
// RobotModel: a robot parsed once from URDF and shared, read-only, by every
// query (the Model half of the Model/Data split, docs/robots.md). Per-query
// scratch lives in RobotData (forward.h) or in the caller.
//
// Units: metres, radians, seconds. Every pose maps a child frame into its
// parent frame; link poses from forward kinematics are in the root link frame.

#include <Eigen/Core>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/convex.h"

namespace kvp::kinematics {

using geometry::Pose;
using geometry::Vec3;

enum class JointType { kFixed, kRevolute, kContinuous, kPrismatic };

// "fixed", "revolute", "continuous", "prismatic".
const char* toString(JointType type);

struct JointLimits {
  double lower = 0.0;     // rad or m; -inf for continuous joints
  double upper = 0.0;     // rad or m; +inf for continuous joints
  double velocity = 0.0;  // rad/s or m/s; 0 = not given in the URDF
  double effort = 0.0;    // N·m or N; 0 = not given
};

struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  int parent_link = -1;
  int child_link = -1;
  Pose origin = Pose::Identity();  // joint frame in the parent link frame
  Vec3 axis = Vec3::UnitZ();       // unit, in the joint frame
  JointLimits limits;
  // A mimic joint follows `mimic_joint`: value = multiplier * q[source] + offset.
  int mimic_joint = -1;
  double mimic_multiplier = 1.0;
  double mimic_offset = 0.0;
  // Index into the configuration vector, or -1 (fixed and mimic joints).
  int variable = -1;

  bool moves() const { return type != JointType::kFixed; }
};

// One <collision> element, as written in the URDF.
struct CollisionShape {
  enum class Kind { kBox, kCylinder, kSphere, kMesh };
  Kind kind = Kind::kBox;
  Vec3 size = Vec3::Zero();        // box edge lengths
  double radius = 0.0;             // cylinder, sphere
  double length = 0.0;             // cylinder (along z)
  std::string mesh_file;           // resolved absolute path (kMesh)
  std::string mesh_uri;            // as written in the URDF (kMesh)
  Vec3 scale = Vec3::Ones();       // mesh scale
  Pose origin = Pose::Identity();  // shape frame in the link frame
};

struct Link {
  std::string name;
  int parent_joint = -1;  // -1 for the root
  std::vector<int> child_joints;
  std::vector<CollisionShape> collision;
  // The collision volume in the link frame (empty if the link has no
  // collision elements or no VolumeBuilder was given).
  geometry::ConvexSet volume;
};

// Turns a link's collision shapes into one ConvexSet in the link frame. The
// `kvp` layer passes a builder backed by the geometry module's mesh loader and
// volume cache; linkVolumeFromShapes (link_volume.h) is the default.
using VolumeBuilder = std::function<geometry::ConvexSet(const Link& link)>;

struct UrdfOptions {
  // Directories searched for package://NAME/...: a directory D matches if
  // D/NAME exists, or if D itself is named NAME.
  std::vector<std::string> package_paths;
  // Builds link volumes; empty = links get no volume (kinematics only).
  VolumeBuilder volume_builder;
  // Canonical folders every mesh the URDF names must lie in once resolved
  // (symbolic links followed; kvp::insideRoots); empty = anywhere. A server
  // sets its model roots, so that a URDF inside them cannot name a file
  // outside.
  std::vector<std::string> file_roots;
};

class RobotModel {
 public:
  // Parses a URDF file. Mesh references are resolved relative to its folder.
  // @throws kvp::NotFoundError (file, mesh), kvp::IoError, kvp::ParseError
  //   (XML or URDF structure, with the urdfdom message), kvp::ValidationError
  //   (limits, axes, tree, a mesh outside options.file_roots),
  //   kvp::UnsupportedError (floating/planar joints).
  static RobotModel fromUrdfFile(const std::string& path, const UrdfOptions& options = {});
  // As fromUrdfFile, from text; `source` names it in errors, relative mesh
  // paths resolve against `base_dir`.
  static RobotModel fromUrdfString(const std::string& xml, const std::string& source, const std::string& base_dir,
                                   const UrdfOptions& options = {});

  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }
  // Links in topological order (every parent before its children); 0 is the root.
  const std::vector<Link>& links() const { return links_; }
  // Joints in the order of their child links: joint i's child is link i + 1.
  const std::vector<Joint>& joints() const { return joints_; }
  const Link& link(int i) const { return links_[static_cast<std::size_t>(i)]; }
  const Joint& joint(int i) const { return joints_[static_cast<std::size_t>(i)]; }
  int rootLink() const { return 0; }

  // Index or -1.
  int linkIndex(std::string_view name) const;
  int jointIndex(std::string_view name) const;
  // Index; @throws kvp::NotFoundError naming the robot and the closest names.
  int findLink(std::string_view name) const;
  int findJoint(std::string_view name) const;

  // Configuration vectors hold one value per actuated (non-fixed, non-mimic)
  // joint, in topological order.
  int variableCount() const { return static_cast<int>(variable_joints_.size()); }
  int variableJoint(int variable) const { return variable_joints_[static_cast<std::size_t>(variable)]; }
  const Eigen::VectorXd& lowerLimits() const { return lower_; }
  const Eigen::VectorXd& upperLimits() const { return upper_; }
  const Eigen::VectorXd& velocityLimits() const { return velocity_; }
  // Zero, clamped into the limits.
  Eigen::VectorXd neutralConfiguration() const;
  // @throws kvp::ValidationError if q has the wrong size, a non-finite value
  //   or a value outside its joint's limits (by more than `tolerance`).
  void validateConfiguration(const Eigen::VectorXd& q, double tolerance = 1e-9) const;

  // True if link `descendant` is `ancestor` or below it.
  bool isAncestor(int ancestor, int descendant) const;

 private:
  friend class UrdfLoader;
  std::string name_;
  std::string source_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  std::vector<int> variable_joints_;
  Eigen::VectorXd lower_, upper_, velocity_;
};

}  // namespace kvp::kinematics
