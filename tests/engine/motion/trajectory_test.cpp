#include <gtest/gtest.h>

#include <random>

#include "core/error.h"
#include "kinematics/robot_model.h"
#include "motion/trajectory.h"

namespace kvp::motion {
namespace {

const kinematics::RobotModel& ur5() {
  static const auto m =
      kinematics::RobotModel::fromUrdfFile(std::string(KVP_SHARED_DIR) + "/models/ur5/ur5_robot.urdf");
  return m;
}

TEST(Trajectory, LimitsAndBoundaryConditionsHoldAtEverySample) {
  const kinematics::Chain chain(ur5(), "base", "tool0");
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int trial = 0; trial < 20; ++trial) {
    JointPath path;
    for (int w = 0; w < 1 + trial % 5; ++w) {
      Eigen::VectorXd q(6);
      for (int i = 0; i < 6; ++i) q[i] = u(rng);
      path.push_back(q);
    }
    TrajectoryOptions o;
    o.max_acceleration = Eigen::VectorXd::Constant(6, 1.0 + trial % 3);
    o.scale = trial % 2 ? 0.5 : 1.0;
    const Trajectory t = quinticTrajectory(chain, path, o);
    const Eigen::VectorXd vmax = chain.velocityLimits() * o.scale;
    const Eigen::VectorXd amax = o.max_acceleration * o.scale;
    const auto samples = t.sample(0.002);
    ASSERT_GE(samples.size(), 1u);
    // Boundary conditions: start and end at the path's ends, at rest.
    EXPECT_LT((samples.front().position - path.front()).norm(), 1e-12);
    EXPECT_LT((samples.back().position - path.back()).norm(), 1e-12);
    EXPECT_NEAR(samples.back().time, t.duration(), 1e-12);
    for (const auto* s : {&samples.front(), &samples.back()}) {
      EXPECT_LT(s->velocity.norm(), 1e-12);
      EXPECT_LT(s->acceleration.norm(), 1e-9);
    }
    // Every waypoint is passed at rest at its time.
    for (std::size_t w = 0; w < path.size(); ++w) {
      const auto s = t.at(t.waypointTimes()[w]);
      EXPECT_LT((s.position - path[w]).norm(), 1e-9);
      EXPECT_LT(s.velocity.norm(), 1e-9);
    }
    double peak_ratio = 0.0;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const auto& s = samples[k];
      for (int i = 0; i < 6; ++i) {
        ASSERT_LE(std::abs(s.velocity[i]), vmax[i] * (1 + 1e-9)) << "t=" << s.time << " joint " << i;
        ASSERT_LE(std::abs(s.acceleration[i]), amax[i] * (1 + 1e-9)) << "t=" << s.time << " joint " << i;
        peak_ratio = std::max({peak_ratio, std::abs(s.velocity[i]) / vmax[i], std::abs(s.acceleration[i]) / amax[i]});
      }
      // Velocity is the derivative of position (central differences).
      if (k > 0 && k + 1 < samples.size()) {
        const Eigen::VectorXd fd = (samples[k + 1].position - samples[k - 1].position) / (2 * 0.002);
        EXPECT_LT((fd - s.velocity).cwiseAbs().maxCoeff(), 1e-3 * (1 + s.velocity.norm()));
      }
    }
    // Time-optimal for the profile: some joint reaches (almost) a limit.
    if (path.size() > 1) {
      EXPECT_GT(peak_ratio, 0.98);
    }
  }
}

TEST(Trajectory, RejectsMissingLimits) {
  const kinematics::Chain chain(ur5(), "base", "tool0");
  JointPath path{Eigen::VectorXd::Zero(6), Eigen::VectorXd::Constant(6, 0.5)};
  TrajectoryOptions o;
  o.max_velocity = Eigen::VectorXd::Constant(6, 1.0);
  o.max_velocity[2] = 0.0;
  try {
    quinticTrajectory(chain, path, o);
    FAIL();
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("elbow_joint"), std::string::npos) << e.what();
  }
  o.max_velocity.resize(0);
  o.max_acceleration = Eigen::VectorXd::Constant(1, -1.0);
  EXPECT_THROW(quinticTrajectory(chain, path, o), ValidationError);
  o.max_acceleration = Eigen::VectorXd::Constant(1, 1.0);
  o.scale = 0;
  EXPECT_THROW(quinticTrajectory(chain, path, o), ValidationError);
  o.scale = 1;
  EXPECT_THROW(quinticTrajectory(chain, {}, o), ValidationError);
  EXPECT_THROW(quinticTrajectory(chain, {Eigen::VectorXd::Zero(5)}, o), ValidationError);
  EXPECT_THROW(quinticTrajectory(chain, {Eigen::VectorXd::Constant(6, 9.0)}, o), ValidationError);  // outside limits
  const auto t = quinticTrajectory(chain, path, o);
  EXPECT_THROW(t.sample(0.0), ValidationError);
  // A one-waypoint path is a zero-length trajectory at rest.
  const auto still = quinticTrajectory(chain, {path.front()}, o);
  EXPECT_EQ(still.duration(), 0.0);
  EXPECT_EQ(still.sample(0.01).size(), 1u);
}

}  // namespace
}  // namespace kvp::motion
