#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "kinematics/chain.h"
#include "kinematics/forward.h"
#include "kinematics/robot_model.h"
#include "test_robots.h"

namespace kvp::kinematics {
namespace {

// The standard UR5 Denavit-Hartenberg table published by Universal Robots:
// A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i), frame "base" to "tool0".
Pose ur5Dh(const Eigen::VectorXd& q) {
  const double a[6] = {0, -0.425, -0.39225, 0, 0, 0};
  const double d[6] = {0.089159, 0, 0, 0.10915, 0.09465, 0.0823};
  const double alpha[6] = {M_PI / 2, 0, 0, M_PI / 2, -M_PI / 2, 0};
  Pose t = Pose::Identity();
  for (int i = 0; i < 6; ++i) {
    Pose step = Pose::Identity();
    step.rotate(Eigen::AngleAxisd(q[i], Vec3::UnitZ()));
    step.translate(Vec3(0, 0, d[i]));
    step.translate(Vec3(a[i], 0, 0));
    step.rotate(Eigen::AngleAxisd(alpha[i], Vec3::UnitX()));
    t = t * step;
  }
  return t;
}

Eigen::VectorXd randomIn(const Chain& chain, std::mt19937_64& rng) {
  Eigen::VectorXd q(chain.dof());
  for (int i = 0; i < chain.dof(); ++i) {
    const double lo = std::max(chain.lowerLimits()[i], -M_PI), hi = std::min(chain.upperLimits()[i], M_PI);
    q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

TEST(ForwardKinematics, Ur5MatchesThePublishedDhTable) {
  const auto model = RobotModel::fromUrdfFile(test::ur5Path());
  const Chain chain(model, "base", "tool0");
  std::mt19937_64 rng(7);
  for (int k = 0; k < 500; ++k) {
    const Eigen::VectorXd q = k == 0 ? Eigen::VectorXd::Zero(6) : randomIn(chain, rng);
    const Pose got = chain.fk(q);
    const Pose want = ur5Dh(q);
    ASSERT_LT((got.matrix() - want.matrix()).cwiseAbs().maxCoeff(), 1e-9) << "q = " << q.transpose() << "\n"
                                                                          << got.matrix() << "\n"
                                                                          << want.matrix();
  }
}

TEST(ForwardKinematics, ChainAgreesWithTheWholeTree) {
  const auto model = RobotModel::fromUrdfFile(test::yumiPath());
  const Chain chain(model, "yumi_body", "gripper_l_base");
  RobotData data(model);
  std::mt19937_64 rng(3);
  for (int k = 0; k < 100; ++k) {
    Eigen::VectorXd full = model.neutralConfiguration();
    const Eigen::VectorXd q = randomIn(chain, rng);
    chain.toModel(q, full);
    EXPECT_EQ(chain.fromModel(full), q);
    forwardKinematics(model, full, data);
    const Pose body = data.link_poses[static_cast<std::size_t>(model.findLink("yumi_body"))];
    const Pose tip = data.link_poses[static_cast<std::size_t>(model.findLink("gripper_l_base"))];
    EXPECT_LT(((body.inverse() * tip).matrix() - chain.fk(q).matrix()).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(ForwardKinematics, JacobianMatchesFiniteDifferences) {
  const auto model = RobotModel::fromUrdfFile(test::yumiPath());
  Pose tool = Pose::Identity();
  tool.translation() = Vec3(0.01, -0.02, 0.13);
  const Chain chain(model, "yumi_body", "yumi_link_7_r", tool);
  std::mt19937_64 rng(11);
  for (int k = 0; k < 50; ++k) {
    const Eigen::VectorXd q = randomIn(chain, rng);
    Pose pose;
    Jacobian j;
    chain.fkJacobian(q, pose, j);
    EXPECT_LT((pose.matrix() - chain.fk(q).matrix()).norm(), 1e-14);
    const double h = 1e-6;
    for (int i = 0; i < chain.dof(); ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Pose a = chain.fk(qp), b = chain.fk(qm);
      const Vec3 dv = (a.translation() - b.translation()) / (2 * h);
      const Eigen::AngleAxisd dr(a.linear() * b.linear().transpose());
      const Vec3 dw = dr.axis() * dr.angle() / (2 * h);
      EXPECT_LT((dv - j.col(i).head<3>()).norm(), 1e-7) << "joint " << i;
      EXPECT_LT((dw - j.col(i).tail<3>()).norm(), 1e-7) << "joint " << i;
    }
  }
}

TEST(ForwardKinematics, PrismaticAndFixedJoints) {
  UrdfOptions o;
  o.package_paths = {test::dataPath("pkg")};
  const auto model = RobotModel::fromUrdfFile(test::dataPath("toy_arm.urdf"), o);
  const Chain chain(model, "base", "tool");
  ASSERT_EQ(chain.dof(), 3);  // j1, j2, slide
  EXPECT_TRUE(chain.isPrismatic(2));
  EXPECT_TRUE(chain.isContinuous(1));
  Eigen::VectorXd q(3);
  q << M_PI / 2, 0.0, 0.05;
  const Pose t = chain.fk(q);
  // j1 turns the arm to +y; the slide adds 0.05 along the (turned) x axis.
  EXPECT_LT((t.translation() - Vec3(0, 0.2 + 0.05 + 0.05, 0.4)).norm(), 1e-12) << t.translation().transpose();
  Pose pose;
  Jacobian j;
  chain.fkJacobian(q, pose, j);
  EXPECT_LT((j.col(2).head<3>() - Vec3(0, 1, 0)).norm(), 1e-12);
  EXPECT_LT(j.col(2).tail<3>().norm(), 1e-15);
}

}  // namespace
}  // namespace kvp::kinematics
