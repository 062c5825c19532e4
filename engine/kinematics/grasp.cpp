#include "kinematics/grasp.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace kvp::kinematics {

std::vector<GraspCandidate> graspCandidates(const Pose& object, const GraspOptions& o) {
  if (!object.matrix().allFinite()) throw ValidationError("grasp: object pose is not finite");
  if (!(o.step > 1e-6) || !std::isfinite(o.step)) throw ValidationError("grasp: step must be > 0 rad");
  for (double d : {o.approach_distance, o.retreat_distance, o.standoff}) {
    if (!(d >= 0) || !std::isfinite(d)) throw ValidationError("grasp: distances must be finite and >= 0");
  }
  if (!std::isfinite(o.height)) throw ValidationError("grasp: height must be finite");
  if (o.approach_axis.norm() < 1e-9 || o.closing_axis.norm() < 1e-9 ||
      std::abs(o.approach_axis.normalized().dot(o.closing_axis.normalized())) > 1e-6) {
    throw ValidationError("grasp: approach and closing axes must be orthogonal non-zero vectors");
  }
  // Tool axes as columns of a rotation in the tool frame: approach, closing, their cross.
  Eigen::Matrix3d tool_axes;
  const Vec3 a = o.approach_axis.normalized(), c = o.closing_axis.normalized();
  tool_axes << a, c, a.cross(c);
  std::vector<GraspCandidate> out;
  const int n = static_cast<int>(std::floor((2.0 * M_PI - 1e-9) / o.step)) + 1;
  for (int k = 0; k < n; ++k) {
    const double angle = k * o.step;
    // In the object frame: the gripper sits at -standoff along the horizontal
    // direction d(angle) and approaches along +d; closing stays horizontal.
    const Vec3 dir(std::cos(angle), std::sin(angle), 0.0);
    const Vec3 closing(-std::sin(angle), std::cos(angle), 0.0);
    Eigen::Matrix3d world_axes;
    world_axes << dir, closing, dir.cross(closing);
    GraspCandidate g;
    g.angle = angle;
    Pose local = Pose::Identity();
    local.linear() = world_axes * tool_axes.transpose();
    local.translation() = Vec3(0, 0, o.height) - o.standoff * dir;
    g.grasp = object * local;
    Pose back = local;
    back.translation() -= o.approach_distance * dir;
    g.approach = object * back;
    Pose up = local;
    up.translation().z() += o.retreat_distance;
    g.retreat = object * up;
    out.push_back(g);
  }
  return out;
}

std::vector<GraspSolution> solveGrasps(const IkSolver& solver, const std::vector<GraspCandidate>& candidates,
                                       const Eigen::VectorXd& reference, const IkOptions& options) {
  solver.chain().checkSize(reference);
  std::vector<GraspSolution> out;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const auto& c = candidates[i];
    const IkResult grasp = solver.solve(c.grasp, reference, options);
    if (!grasp.solved()) continue;
    const IkResult approach = solver.solve(c.approach, grasp.q, options);
    if (!approach.solved()) continue;
    const IkResult retreat = solver.solve(c.retreat, grasp.q, options);
    if (!retreat.solved()) continue;
    out.push_back({static_cast<int>(i), grasp.q, approach.q, retreat.q, (grasp.q - reference).norm()});
  }
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.distance < b.distance; });
  return out;
}

}  // namespace kvp::kinematics
