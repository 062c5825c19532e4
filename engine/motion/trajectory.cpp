#include "motion/trajectory.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"

namespace kvp::motion {

namespace {

constexpr double kPeakVelocity = 1.875;                  // max s'(τ), at τ = 1/2
const double kPeakAcceleration = 10.0 / std::sqrt(3.0);  // max |s''(τ)|, at τ = (3 ∓ √3)/6

}  // namespace

Trajectory quinticTrajectory(const kinematics::Chain& chain, const JointPath& path, const TrajectoryOptions& options) {
  validatePath(chain, path);
  const Eigen::Index n = chain.dof();
  if (!(options.scale > 0 && options.scale <= 1)) throw ValidationError("trajectory: scale must be in (0, 1]");
  Eigen::VectorXd vel = options.max_velocity.size() == 0 ? chain.velocityLimits() : options.max_velocity;
  Eigen::VectorXd acc = options.max_acceleration.size() == 1 ? Eigen::VectorXd::Constant(n, options.max_acceleration[0])
                                                             : options.max_acceleration;
  if (vel.size() != n || acc.size() != n) {
    throw ValidationError("trajectory: limits need " + std::to_string(n) + " values (or one acceleration)");
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& name = chain.jointNames()[static_cast<std::size_t>(i)];
    if (!(vel[i] > 0) || !std::isfinite(vel[i])) {
      throw ValidationError("joint '" + name + "' has no usable velocity limit (" + std::to_string(vel[i]) +
                            "): give one in the URDF or in TrajectoryOptions::max_velocity");
    }
    if (!(acc[i] > 0) || !std::isfinite(acc[i])) {
      throw ValidationError("joint '" + name + "': acceleration limit must be > 0");
    }
  }
  vel *= options.scale;
  acc *= options.scale;
  Trajectory t;
  t.waypoints_ = path;
  t.times_.push_back(0.0);
  for (std::size_t s = 1; s < path.size(); ++s) {
    double duration = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d = std::abs(path[s][i] - path[s - 1][i]);
      duration = std::max({duration, kPeakVelocity * d / vel[i], std::sqrt(kPeakAcceleration * d / acc[i])});
    }
    t.durations_.push_back(duration);
    t.times_.push_back(t.times_.back() + duration);
  }
  return t;
}

TrajectorySample Trajectory::at(double time) const {
  TrajectorySample out;
  if (waypoints_.empty()) return out;
  time = std::clamp(time, 0.0, duration());
  out.time = time;
  const Eigen::Index n = waypoints_.front().size();
  // The segment holding `time` (zero-length segments are skipped).
  std::size_t s = static_cast<std::size_t>(std::upper_bound(times_.begin(), times_.end(), time) - times_.begin());
  s = std::clamp<std::size_t>(s, 1, times_.size() - 1);
  if (durations_.empty() || durations_[s - 1] <= 0.0) {
    out.position = waypoints_[std::min(s, waypoints_.size() - 1)];
    if (durations_.empty()) out.position = waypoints_.front();
    out.velocity = Eigen::VectorXd::Zero(n);
    out.acceleration = Eigen::VectorXd::Zero(n);
    return out;
  }
  const double T = durations_[s - 1];
  const double tau = std::clamp((time - times_[s - 1]) / T, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau, t4 = t3 * tau, t5 = t4 * tau;
  const double pos = 10 * t3 - 15 * t4 + 6 * t5;
  const double vel = (30 * t2 - 60 * t3 + 30 * t4) / T;
  const double acc = (60 * tau - 180 * t2 + 120 * t3) / (T * T);
  const Eigen::VectorXd d = waypoints_[s] - waypoints_[s - 1];
  out.position = waypoints_[s - 1] + d * pos;
  out.velocity = d * vel;
  out.acceleration = d * acc;
  return out;
}

std::vector<TrajectorySample> Trajectory::sample(double dt) const {
  if (!(dt > 0) || !std::isfinite(dt)) throw ValidationError("trajectory: sample period must be > 0 s");
  std::vector<TrajectorySample> out;
  if (waypoints_.empty()) return out;
  const double total = duration();
  const auto count = static_cast<std::size_t>(std::floor(total / dt));
  if (count > 10'000'000) throw ValidationError("trajectory: sample period too small for the duration");
  for (std::size_t k = 0; k <= count; ++k) out.push_back(at(static_cast<double>(k) * dt));
  if (out.back().time < total - 1e-12) out.push_back(at(total));
  return out;
}

}  // namespace kvp::motion
