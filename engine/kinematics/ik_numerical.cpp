// Levenberg-Marquardt IK with joint-limit clamping and seeded random restarts.

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.h"
#include "kinematics/ik.h"

namespace kvp::kinematics {

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;

constexpr int kStallWindow = 10;

// Pose error as a twist in the base frame: translation, then rotation vector.
Vec6 poseError(const Pose& target, const Pose& current) {
  Vec6 e;
  e.head<3>() = target.translation() - current.translation();
  const Eigen::AngleAxisd aa(target.linear() * current.linear().transpose());
  e.tail<3>() = aa.axis() * aa.angle();
  return e;
}

// Range used for random restarts: continuous joints draw from [-π, π].
void sampleRange(const Chain& chain, Eigen::Index i, double& lo, double& hi) {
  // Revolute joints turning more than a full circle repeat themselves:
  // [-π, π] (within the limits) covers every orientation.
  lo = chain.lowerLimits()[i];
  hi = chain.upperLimits()[i];
  if (!chain.isPrismatic(static_cast<int>(i)) && hi - lo > 2 * M_PI) {
    lo = std::max(lo, -M_PI);
    hi = std::min(hi, M_PI);
  }
  if (!std::isfinite(lo)) lo = -M_PI;
  if (!std::isfinite(hi)) hi = M_PI;
}

// Attempt 0 starts at the seed; later attempts at random points of the
// restart ranges (deterministic for a given generator state).
void startingPoint(const Chain& chain, int attempt, const Eigen::VectorXd& seed, std::mt19937_64& rng,
                   Eigen::VectorXd& q) {
  if (attempt == 0) {
    q = seed;
    return;
  }
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (Eigen::Index i = 0; i < chain.dof(); ++i) {
    double lo, hi;
    sampleRange(chain, i, lo, hi);
    q[i] = lo + (hi - lo) * unit(rng);
  }
}

}  // namespace

double positionError(const Pose& a, const Pose& b) { return (a.translation() - b.translation()).norm(); }

double rotationError(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.linear() * b.linear().transpose()).angle();
}

bool NumericalIk::descend(const Pose& target, Eigen::VectorXd& q, const IkOptions& options, int& iterations) const {
  const Eigen::Index n = chain_.dof();
  q = q.cwiseMax(chain_.lowerLimits()).cwiseMin(chain_.upperLimits());
  Pose pose;
  Jacobian jac(6, n);
  chain_.fkJacobian(q, pose, jac);
  Vec6 e = poseError(target, pose);
  double cost = e.squaredNorm();
  double lambda = 1e-3;
  Eigen::MatrixXd h(n, n);
  Eigen::VectorXd g(n), trial(n);
  Pose trial_pose;
  Jacobian trial_jac(6, n);
  double checkpoint = cost;
  for (int it = 0; it < options.max_iterations; ++it) {
    if (e.head<3>().norm() <= options.position_tolerance && e.tail<3>().norm() <= options.rotation_tolerance) {
      return true;
    }
    // A descent that has not halved its error in kStallWindow iterations is
    // in a local minimum or against a limit: give up, the caller restarts.
    if (it > 0 && it % kStallWindow == 0) {
      if (cost > 0.25 * checkpoint) break;
      checkpoint = cost;
    }
    ++iterations;
    h.noalias() = jac.transpose() * jac;
    g.noalias() = jac.transpose() * e;
    bool improved = false;
    // Raise the damping until a step lowers the error (at most a few tries).
    for (int tries = 0; tries < 6 && !improved; ++tries) {
      Eigen::MatrixXd damped = h;
      damped.diagonal().array() += lambda * (1.0 + h.diagonal().array());
      trial = q + damped.ldlt().solve(g);
      trial = trial.cwiseMax(chain_.lowerLimits()).cwiseMin(chain_.upperLimits());
      chain_.fkJacobian(trial, trial_pose, trial_jac);
      const Vec6 te = poseError(target, trial_pose);
      const double tcost = te.squaredNorm();
      if (tcost < cost) {
        q = trial;
        jac = trial_jac;
        e = te;
        cost = tcost;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;  // stuck (a limit or a local minimum): let the caller restart
  }
  return e.head<3>().norm() <= options.position_tolerance && e.tail<3>().norm() <= options.rotation_tolerance;
}

IkResult NumericalIk::solve(const Pose& target, const Eigen::VectorXd& seed, const IkOptions& options) const {
  chain_.checkSize(seed);
  if (!target.matrix().allFinite()) throw ValidationError("IK target pose is not finite");
  IkResult result;
  std::mt19937_64 rng(options.seed);
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd q(chain_.dof());
  for (int attempt = 0; attempt <= options.restarts; ++attempt) {
    startingPoint(chain_, attempt, seed, rng, q);
    ++result.attempts;
    const bool ok = descend(target, q, options, result.iterations);
    const Pose p = chain_.fk(q);
    const double pe = positionError(target, p), re = rotationError(target, p);
    if (ok || pe + re < best) {
      best = pe + re;
      result.q = q;
      result.position_error = pe;
      result.rotation_error = re;
    }
    if (ok) {
      result.status = IkStatus::kSolved;
      return result;
    }
  }
  return result;
}

std::vector<Eigen::VectorXd> NumericalIk::solveAll(const Pose& target, const Eigen::VectorXd& seed,
                                                   const IkOptions& options) const {
  chain_.checkSize(seed);
  if (!target.matrix().allFinite()) throw ValidationError("IK target pose is not finite");
  std::vector<Eigen::VectorXd> out;
  std::mt19937_64 rng(options.seed);
  Eigen::VectorXd q(chain_.dof());
  for (int attempt = 0; attempt <= options.restarts; ++attempt) {
    startingPoint(chain_, attempt, seed, rng, q);
    int iterations = 0;
    if (!descend(target, q, options, iterations)) continue;
    addDistinct(out, q);
  }
  sortNearest(out, seed);
  return out;
}

void addDistinct(std::vector<Eigen::VectorXd>& solutions, const Eigen::VectorXd& q) {
  const bool duplicate =
      std::any_of(solutions.begin(), solutions.end(), [&](const Eigen::VectorXd& s) { return (s - q).norm() < 1e-6; });
  if (!duplicate) solutions.push_back(q);
}

void sortNearest(std::vector<Eigen::VectorXd>& solutions, const Eigen::VectorXd& seed) {
  std::stable_sort(solutions.begin(), solutions.end(),
                   [&](const auto& a, const auto& b) { return (a - seed).squaredNorm() < (b - seed).squaredNorm(); });
}

bool wrapIntoLimits(const Chain& chain, Eigen::VectorXd& q, const Eigen::VectorXd& reference) {
  constexpr double kTwoPi = 2.0 * M_PI;
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    if (chain.isPrismatic(static_cast<int>(i))) {
      if (q[i] < chain.lowerLimits()[i] - 1e-9 || q[i] > chain.upperLimits()[i] + 1e-9) return false;
      continue;
    }
    const double lo = chain.lowerLimits()[i], hi = chain.upperLimits()[i];
    // Representative nearest to the reference, then shifted into the limits if needed.
    double v = q[i] + kTwoPi * std::round((reference[i] - q[i]) / kTwoPi);
    if (std::isfinite(lo) && v < lo - 1e-9) v += kTwoPi * std::ceil((lo - 1e-9 - v) / kTwoPi);
    if (std::isfinite(hi) && v > hi + 1e-9) v -= kTwoPi * std::ceil((v - hi - 1e-9) / kTwoPi);
    if ((std::isfinite(lo) && v < lo - 1e-9) || (std::isfinite(hi) && v > hi + 1e-9)) return false;
    q[i] = std::clamp(v, lo, hi);
  }
  return true;
}

std::unique_ptr<IkSolver> makeIkSolver(const Chain& chain) {
  if (UrAnalyticIk::fits(chain)) return std::make_unique<UrAnalyticIk>(chain);
  return std::make_unique<NumericalIk>(chain);
}

}  // namespace kvp::kinematics
