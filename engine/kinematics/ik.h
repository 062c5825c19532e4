#pragma once
// Inverse kinematics of a Chain: the tool pose (in the chain's base frame) to
// joint values. Two solvers share one interface: NumericalIk (Levenberg-
// Marquardt, any chain) and UrAnalyticIk (closed form, UR-type 6R arms, all
// eight solutions). makeIkSolver picks the closed form when the chain fits.
// Outcomes are values: "no solution" is an empty result, never an exception.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "kinematics/chain.h"

namespace kvp::kinematics {

struct IkOptions {
  int max_iterations = 200;           // per attempt (numerical)
  int restarts = 30;                  // random restarts after the seeded attempt (numerical)
  double position_tolerance = 1e-10;  // m
  double rotation_tolerance = 1e-10;  // rad
  std::uint64_t seed = 1;             // restarts are drawn from this seed: same input, same answer
};

enum class IkStatus { kSolved, kNoSolution };

struct IkResult {
  IkStatus status = IkStatus::kNoSolution;
  Eigen::VectorXd q;            // best found (even if not solved)
  double position_error = 0.0;  // m, |p_target - p|
  double rotation_error = 0.0;  // rad, angle of R_target R^T
  int iterations = 0;           // total over attempts
  int attempts = 0;

  bool solved() const { return status == IkStatus::kSolved; }
};

// Position (m) and rotation (rad) distance between two poses.
double positionError(const Pose& a, const Pose& b);
double rotationError(const Pose& a, const Pose& b);

class IkSolver {
 public:
  virtual ~IkSolver() = default;
  virtual const Chain& chain() const = 0;
  // One solution within joint limits, preferring one near `seed` (the seeded
  // attempt of the numerical solver; the nearest of the closed-form set).
  // @throws kvp::ValidationError if seed has the wrong size or is not finite.
  virtual IkResult solve(const Pose& target, const Eigen::VectorXd& seed, const IkOptions& options = {}) const = 0;
  // Distinct solutions within limits (closed form: all, up to eight; numerical:
  // those found from the seed and the restarts), nearest to `seed` first.
  virtual std::vector<Eigen::VectorXd> solveAll(const Pose& target, const Eigen::VectorXd& seed,
                                                const IkOptions& options = {}) const = 0;
  virtual const char* name() const = 0;
};

class NumericalIk final : public IkSolver {
 public:
  explicit NumericalIk(Chain chain) : chain_(std::move(chain)) {}
  const Chain& chain() const override { return chain_; }
  IkResult solve(const Pose& target, const Eigen::VectorXd& seed, const IkOptions& options = {}) const override;
  std::vector<Eigen::VectorXd> solveAll(const Pose& target, const Eigen::VectorXd& seed,
                                        const IkOptions& options = {}) const override;
  const char* name() const override { return "numerical"; }

  // One Levenberg-Marquardt descent from q (clamped into limits); updates q.
  // Returns true when both tolerances are met. `iterations` is incremented.
  bool descend(const Pose& target, Eigen::VectorXd& q, const IkOptions& options, int& iterations) const;

 private:
  Chain chain_;
};

// Closed-form IK for "UR-type" 6R chains: joint 1 perpendicular to joint 2;
// joints 2, 3, 4 parallel; joint 5 perpendicular to 4; axes 5 and 6 meet at a
// right angle. The geometry is read from the chain at q = 0 (no DH table is
// needed) and checked; construction throws kvp::UnsupportedError otherwise.
class UrAnalyticIk final : public IkSolver {
 public:
  explicit UrAnalyticIk(Chain chain);
  // True if the chain has the UR structure (what the constructor checks).
  static bool fits(const Chain& chain);

  const Chain& chain() const override { return chain_; }
  IkResult solve(const Pose& target, const Eigen::VectorXd& seed, const IkOptions& options = {}) const override;
  std::vector<Eigen::VectorXd> solveAll(const Pose& target, const Eigen::VectorXd& seed,
                                        const IkOptions& options = {}) const override;
  const char* name() const override { return "ur-analytic"; }

  // All solutions of the 2x2x2 branches (shoulder, wrist, elbow), in that
  // fixed order, without limit filtering or wrapping; each verified by FK to
  // 1e-7. At a wrist singularity joint 6 is set to 0.
  std::vector<Eigen::VectorXd> solveRaw(const Pose& target) const;

  struct Geometry;  // the arm's axes and offsets (ik_ur.cpp)

 private:
  Chain chain_;
  std::shared_ptr<const Geometry> g_;
};

// UrAnalyticIk if the chain fits, else NumericalIk.
std::unique_ptr<IkSolver> makeIkSolver(const Chain& chain);

// Wraps each revolute value by multiples of 2π to lie within its limits,
// choosing the representative nearest to `reference`; returns false if some
// value has no representative within limits.
bool wrapIntoLimits(const Chain& chain, Eigen::VectorXd& q, const Eigen::VectorXd& reference);

// Appends `q` to `solutions` unless one already lies within 1e-6 of it.
void addDistinct(std::vector<Eigen::VectorXd>& solutions, const Eigen::VectorXd& q);
// Orders solutions by distance from `seed` (stable, so deterministic).
void sortNearest(std::vector<Eigen::VectorXd>& solutions, const Eigen::VectorXd& seed);

}  // namespace kvp::kinematics
