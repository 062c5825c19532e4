#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "core/error.h"
#include "kinematics/ik.h"
#include "kinematics/robot_model.h"
#include "test_robots.h"

namespace kvp::kinematics {
namespace {

Eigen::VectorXd randomIn(const Chain& chain, std::mt19937_64& rng) {
  Eigen::VectorXd q(chain.dof());
  for (int i = 0; i < chain.dof(); ++i) {
    const double lo = std::max(chain.lowerLimits()[i], -M_PI), hi = std::min(chain.upperLimits()[i], M_PI);
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

// Equal as angles (mod 2π) joint by joint.
bool sameAngles(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double tol) {
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (std::abs(std::remainder(a[i] - b[i], 2 * M_PI)) > tol) return false;
  return true;
}

class Ur5Ik : public ::testing::Test {
 protected:
  RobotModel model = RobotModel::fromUrdfFile(test::ur5Path());
  Chain chain{model, "base", "tool0"};
};

TEST_F(Ur5Ik, NumericalRoundTrip) {
  NumericalIk ik(chain);
  std::mt19937_64 rng(2024);
  int solved = 0;
  double worst = 0;
  const int kPoses = 1000;
  for (int k = 0; k < kPoses; ++k) {
    const Eigen::VectorXd truth = randomIn(chain, rng);
    const Pose target = chain.fk(truth);
    IkOptions o;
    o.seed = static_cast<std::uint64_t>(k);
    const IkResult r = ik.solve(target, Eigen::VectorXd::Zero(6), o);
    if (!r.solved()) continue;
    ++solved;
    ASSERT_TRUE(chain.withinLimits(r.q));
    const Pose back = chain.fk(r.q);
    worst = std::max({worst, positionError(target, back), rotationError(target, back)});
  }
  EXPECT_GE(solved, kPoses * 99 / 100);
  EXPECT_LT(worst, 1e-6);
}

TEST_F(Ur5Ik, ClosedFormFindsAllEightSolutions) {
  ASSERT_TRUE(UrAnalyticIk::fits(chain));
  UrAnalyticIk ik(chain);
  std::mt19937_64 rng(99);
  int with_truth = 0, eight = 0;
  const int kPoses = 1000;
  for (int k = 0; k < kPoses; ++k) {
    const Eigen::VectorXd truth = randomIn(chain, rng);
    const Pose target = chain.fk(truth);
    const auto all = ik.solveRaw(target);
    eight += all.size() == 8;
    bool found = false;
    for (const auto& q : all) {
      const Pose back = chain.fk(q);
      ASSERT_LT(positionError(target, back), 1e-9);
      ASSERT_LT(rotationError(target, back), 1e-9);
      found = found || sameAngles(q, truth, 1e-6);
    }
    with_truth += found;
    // Pairwise distinct.
    for (std::size_t i = 0; i < all.size(); ++i)
      for (std::size_t j = i + 1; j < all.size(); ++j) EXPECT_FALSE(sameAngles(all[i], all[j], 1e-9));
  }
  EXPECT_GE(with_truth, kPoses * 999 / 1000);  // the configuration we started from is among them
  // Not every branch reaches every pose (the elbow's planar reach depends on
  // the shoulder and wrist branches), but most random poses have all eight.
  EXPECT_GE(eight, kPoses / 2);
}

TEST_F(Ur5Ik, EightSolutionsAtATypicalPose) {
  UrAnalyticIk ik(chain);
  Eigen::VectorXd q(6);
  q << 0.3, -1.2, 1.0, -0.5, 1.1, 0.2;
  const Pose target = chain.fk(q);
  const auto all = ik.solveRaw(target);
  ASSERT_EQ(all.size(), 8u);
  // The branches differ in joint 1 (two values), joint 5 (four) and joint 3 (eight).
  std::vector<double> q1, q5;
  for (const auto& s : all) {
    bool seen1 = false, seen5 = false;
    for (double v : q1) seen1 = seen1 || std::abs(std::remainder(v - s[0], 2 * M_PI)) < 1e-6;
    for (double v : q5) seen5 = seen5 || std::abs(std::remainder(v - s[4], 2 * M_PI)) < 1e-6;
    if (!seen1) q1.push_back(s[0]);
    if (!seen5) q5.push_back(s[4]);
  }
  EXPECT_EQ(q1.size(), 2u);
  EXPECT_EQ(q5.size(), 4u);
}

TEST_F(Ur5Ik, ClosedFormAndNumericalAgree) {
  UrAnalyticIk closed(chain);
  NumericalIk numerical(chain);
  std::mt19937_64 rng(5);
  int compared = 0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd truth = randomIn(chain, rng);
    const Pose target = chain.fk(truth);
    IkOptions o;
    o.seed = static_cast<std::uint64_t>(k);
    // Seeded near any closed-form solution, the numerical solver returns one
    // of the closed-form set (that one, unless another is as close).
    const auto all = closed.solveRaw(target);
    ASSERT_FALSE(all.empty());
    auto inSet = [&](const Eigen::VectorXd& x) {
      for (const auto& q : all)
        if (sameAngles(x, q, 1e-6)) return true;
      return false;
    };
    for (const auto& q : all) {
      Eigen::VectorXd seed = q + Eigen::VectorXd::Constant(6, 0.05);
      if (!chain.withinLimits(seed)) continue;
      const IkResult r = numerical.solve(target, seed, o);
      ASSERT_TRUE(r.solved());
      EXPECT_TRUE(inSet(r.q)) << r.q.transpose();
      double nearest_other = 1e9;
      for (const auto& other : all)
        if (!sameAngles(other, q, 1e-9)) nearest_other = std::min(nearest_other, (other - q).norm());
      if (nearest_other > 0.5) {
        EXPECT_TRUE(sameAngles(r.q, q, 1e-6)) << r.q.transpose() << " vs " << q.transpose();
      }
      ++compared;
    }
    // From random seeds: every numerical answer is one of the closed-form set.
    for (int s = 0; s < 5; ++s) {
      IkOptions os = o;
      os.seed = static_cast<std::uint64_t>(1000 * k + s);
      std::mt19937_64 srng(os.seed);
      const IkResult r = numerical.solve(target, randomIn(chain, srng), os);
      if (r.solved()) {
        EXPECT_TRUE(inSet(r.q)) << r.q.transpose();
      }
    }
  }
  EXPECT_GT(compared, 1000);
}

TEST_F(Ur5Ik, SolveAllWrapsIntoLimitsNearTheSeed) {
  UrAnalyticIk ik(chain);
  Eigen::VectorXd truth(6);
  truth << 0.3, -1.2, 1.0, -0.5, 1.1, 0.2;
  const Eigen::VectorXd seed =
      truth + Eigen::VectorXd::Constant(6, 2 * M_PI) * 0.0 + (Eigen::VectorXd(6) << 4.0, 0, 0, 0, 0, 0).finished();
  const auto all = ik.solveAll(chain.fk(truth), seed);
  ASSERT_FALSE(all.empty());
  for (const auto& q : all) EXPECT_TRUE(chain.withinLimits(q));
  for (std::size_t i = 1; i < all.size(); ++i) EXPECT_LE((all[i - 1] - seed).norm(), (all[i] - seed).norm());
  const IkResult best = ik.solve(chain.fk(truth), truth);
  ASSERT_TRUE(best.solved());
  EXPECT_LT((best.q - truth).norm(), 1e-8);
}

TEST_F(Ur5Ik, UnreachableIsAnEmptyAnswer) {
  UrAnalyticIk closed(chain);
  NumericalIk numerical(chain);
  Pose far = Pose::Identity();
  far.translation() = Vec3(2.0, 0, 0.3);  // the UR5 reaches about 0.95 m
  EXPECT_TRUE(closed.solveAll(far, Eigen::VectorXd::Zero(6)).empty());
  IkOptions o;
  o.restarts = 3;
  const IkResult r = numerical.solve(far, Eigen::VectorXd::Zero(6), o);
  EXPECT_FALSE(r.solved());
  EXPECT_GT(r.position_error, 0.5);
  EXPECT_THROW(numerical.solve(far, Eigen::VectorXd::Zero(5)), ValidationError);
}

TEST_F(Ur5Ik, MakeIkSolverPicksTheClosedForm) {
  EXPECT_STREQ(makeIkSolver(chain)->name(), "ur-analytic");
  const Chain wrist(model, "base", "wrist_2_link");
  EXPECT_STREQ(makeIkSolver(wrist)->name(), "numerical");
  EXPECT_THROW(UrAnalyticIk{wrist}, UnsupportedError);
}

TEST(NumericalIk, DeterministicForASeed) {
  const auto model = RobotModel::fromUrdfFile(test::yumiPath());
  const Chain chain(model, "yumi_body", "gripper_r_base");
  NumericalIk ik(chain);
  std::mt19937_64 rng(8);
  const Pose target = chain.fk(randomIn(chain, rng));
  IkOptions o;
  o.seed = 42;
  const auto a = ik.solve(target, Eigen::VectorXd::Zero(7), o);
  const auto b = ik.solve(target, Eigen::VectorXd::Zero(7), o);
  ASSERT_TRUE(a.solved());
  EXPECT_EQ(a.q, b.q);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(NumericalIk, YumiRoundTripWithinLimits) {
  const auto model = RobotModel::fromUrdfFile(test::yumiPath());
  const Chain chain(model, "yumi_body", "gripper_l_base");
  NumericalIk ik(chain);
  std::mt19937_64 rng(17);
  int solved = 0;
  const int kPoses = 300;
  for (int k = 0; k < kPoses; ++k) {
    const Pose target = chain.fk(randomIn(chain, rng));
    IkOptions o;
    o.seed = static_cast<std::uint64_t>(k);
    const auto r = ik.solve(target, Eigen::VectorXd::Zero(7), o);
    if (!r.solved()) continue;
    ++solved;
    ASSERT_TRUE(chain.withinLimits(r.q));
    ASSERT_LT(positionError(target, chain.fk(r.q)), 1e-6);
    ASSERT_LT(rotationError(target, chain.fk(r.q)), 1e-6);
  }
  EXPECT_GE(solved, kPoses * 97 / 100);
}

}  // namespace
}  // namespace kvp::kinematics
