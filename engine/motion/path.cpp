#include "motion/path.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace kvp::motion {

void validatePath(const kinematics::Chain& chain, const JointPath& path) {
  if (path.empty()) throw ValidationError("path has no waypoints");
  for (std::size_t w = 0; w < path.size(); ++w) {
    const auto& q = path[w];
    if (q.size() != chain.dof()) {
      throw ValidationError("path waypoint " + std::to_string(w) + ": chain has " + std::to_string(chain.dof()) +
                            " joints, got " + std::to_string(q.size()) + " values");
    }
    for (Eigen::Index i = 0; i < q.size(); ++i) {
      const auto& name = chain.jointNames()[static_cast<std::size_t>(i)];
      if (!std::isfinite(q[i])) {
        throw ValidationError("path waypoint " + std::to_string(w) + ", joint '" + name + "': not finite");
      }
      if (q[i] < chain.lowerLimits()[i] - 1e-9 || q[i] > chain.upperLimits()[i] + 1e-9) {
        std::ostringstream msg;
        msg << "path waypoint " << w << ", joint '" << name << "': " << q[i] << " is outside ["
            << chain.lowerLimits()[i] << ", " << chain.upperLimits()[i] << "]";
        throw ValidationError(msg.str());
      }
    }
  }
}

double pathLength(const JointPath& path) {
  double sum = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) sum += (path[i] - path[i - 1]).norm();
  return sum;
}

JointPath densify(const JointPath& path, double max_step) {
  if (!(max_step > 0)) throw ValidationError("densify: step must be > 0");
  JointPath out;
  if (path.empty()) return out;
  out.push_back(path.front());
  for (std::size_t i = 1; i < path.size(); ++i) {
    const Eigen::VectorXd d = path[i] - path[i - 1];
    const int n = std::max(1, static_cast<int>(std::ceil(d.cwiseAbs().maxCoeff() / max_step)));
    for (int k = 1; k <= n; ++k) out.push_back(path[i - 1] + d * (static_cast<double>(k) / n));
  }
  return out;
}

}  // namespace kvp::motion
